"""The rollout loop, written once: a vector env under NEXT_STEP autoreset, the acting side's
frame stacks, and the goal vector.

Training (:mod:`uavdqn.dqn.trainer`), greedy evaluation (:mod:`uavdqn.evaluation.metrics`) and
flight videos (:mod:`uavdqn.viz.video`) all fly through a :class:`Rollout`. Under Gymnasium's
``NEXT_STEP`` autoreset the step after an episode ends is that sub-env's reset: it ignores the
action, returns the new episode's first observation and is no transition. :class:`RolloutStep`
says which sub-envs really stepped (``stepped``) and whose episode ended (``done``); the frame
stacks restart on a reset step and take the newest frame otherwise.

Example:
    >>> import gymnasium as gym
    >>> import numpy as np
    >>> import uavdqn
    >>> from uavdqn.envs.rollout import Rollout
    >>> rollout = Rollout(gym.make_vec("uavdqn/TinyCity-v0", num_envs=2, width=42, height=42),
    ...                   frame_stack=4)
    >>> _ = rollout.reset(seed=0)
    >>> rollout.stacks.shape
    (2, 4, 42, 42)
    >>> out = rollout.step(np.array([1, 1]))
    >>> out.stepped.tolist(), out.info["event"].tolist()
    ([True, True], ['closer', 'closer'])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np
from gymnasium.vector import VectorEnv


class FrameStacker:
    """The acting side's frame stacks (N, stack, H, W), padded with the first frame at reset.

    Stored channels-last like the replay memory's stacks
    (:func:`uavdqn.dqn.replay.stack_frames`): ``frames`` is a (N, stack, H, W) view of a
    (N, H, W, stack) array, which oneDNN's convolutions read faster.
    """

    def __init__(self, num_envs: int, stack: int, frame: tuple[int, int]) -> None:
        self._pixels = np.zeros((num_envs, *frame, stack), dtype=np.uint8)
        self.frames = self._pixels.transpose(0, 3, 1, 2)

    def reset(self, envs: np.ndarray, frames: np.ndarray) -> None:
        """Fill the stacks of ``envs`` with their first frame."""
        self.frames[envs] = frames[:, None]

    def push(self, envs: np.ndarray, frames: np.ndarray) -> None:
        """Append the newest frame of ``envs`` (a kernel: indexing the strided view with
        ``envs`` copies every stack twice)."""
        _push_frames(self._pixels, np.asarray(envs, dtype=np.int64), frames)


@nb.njit(cache=True, nogil=True)
def _push_frames(pixels: np.ndarray, envs: np.ndarray, frames: np.ndarray) -> None:
    """Shift the stacks (N, H, W, stack) of ``envs`` one frame older and put ``frames`` (one
    (H, W) frame per entry of ``envs``) last."""
    last = pixels.shape[3] - 1
    for k in range(envs.shape[0]):
        e = envs[k]
        for y in range(pixels.shape[1]):
            for x in range(pixels.shape[2]):
                for s in range(last):
                    pixels[e, y, x, s] = pixels[e, y, x, s + 1]
                pixels[e, y, x, last] = frames[k, y, x]


def frame_shape_of(space: Any) -> tuple[int, int]:
    """(H, W) of the image in one sub-env's observation space (a Box, or a Dict's ``image``)."""
    image = space["image"] if hasattr(space, "spaces") and "image" in space.spaces else space
    return tuple(image.shape[:2])  # type: ignore[return-value]


def split_observation(obs: Any) -> tuple[np.ndarray, np.ndarray | None]:
    """(frames (N, H, W), goal vectors (N, G) or None) of a batched observation: the image's
    single channel, and the goal of a Dict observation."""
    if isinstance(obs, dict):
        return obs["image"][..., 0], obs["goal"]
    return obs[..., 0], None


@dataclass
class RolloutStep:
    """One step of a :class:`Rollout`, one entry per sub-env.

    Attributes:
        actions: the actions passed in (ignored where ``stepped`` is False).
        frames: (N, H, W) the newest frames; goals: (N, G) goal vectors or None.
        rewards, terminated, truncated, info: what the vector env returned.
        stepped: the sub-envs whose action was applied; False on an autoreset step.
        done: the sub-envs whose episode ended in this step.
    """

    actions: np.ndarray
    frames: np.ndarray
    goals: np.ndarray | None
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    info: dict[str, Any]
    stepped: np.ndarray
    done: np.ndarray

    def outcome(self, i: int) -> str:
        """How sub-env i's ended episode ended: ``destination``, ``collision`` or ``timeout``."""
        return self.info["event"][i] if self.terminated[i] else "timeout"


class Rollout:
    """Frame-stacked flying of a vector env under NEXT_STEP autoreset.

    Args:
        envs: a vector env with Gymnasium's ``NEXT_STEP`` autoreset (``gym.make_vec`` of a
            uavdqn id returns one).
        frame_stack: frames per stack.
    """

    def __init__(self, envs: VectorEnv, frame_stack: int) -> None:
        self.envs = envs
        self.num_envs = envs.num_envs
        self.frame_shape = frame_shape_of(envs.single_observation_space)
        self.stacker = FrameStacker(self.num_envs, frame_stack, self.frame_shape)
        self.goals: np.ndarray | None = None
        self._resetting = np.zeros(self.num_envs, dtype=bool)

    @property
    def stacks(self) -> np.ndarray:
        """(N, stack, H, W) uint8: what the policy acts on."""
        return self.stacker.frames

    @property
    def single_observation_space(self) -> Any:
        """One sub-env's observation space."""
        return self.envs.single_observation_space

    @property
    def single_action_space(self) -> Any:
        """One sub-env's action space."""
        return self.envs.single_action_space

    def close(self) -> None:
        """Close the vector env."""
        self.envs.close()

    def reset(self, seed: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every sub-env (sub-env i with ``seed + i``); returns (frames, info)."""
        obs, info = self.envs.reset(seed=seed)
        frames, self.goals = split_observation(obs)
        self.stacker.reset(np.arange(self.num_envs), frames)
        self._resetting[:] = False
        return frames, info

    def step(self, actions: np.ndarray) -> RolloutStep:
        """Step all sub-envs and update the stacks."""
        obs, rewards, term, trunc, info = self.envs.step(actions)
        frames, self.goals = split_observation(obs)
        resetting = self._resetting
        idx = np.arange(self.num_envs)
        self.stacker.reset(idx[resetting], frames[resetting])
        self.stacker.push(idx[~resetting], frames[~resetting])
        stepped = ~resetting
        out = RolloutStep(actions, frames, self.goals, rewards, term, trunc, info, stepped,
                          (term | trunc) & stepped)
        self._resetting = term | trunc
        return out
