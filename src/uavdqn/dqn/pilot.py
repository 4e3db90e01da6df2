"""A trained pilot that carries its own contract: :func:`load_pilot` and :class:`Pilot`.

An agent alone (:func:`~uavdqn.dqn.loading.load_agent`) wants stacked frames and a goal
vector; a :class:`Pilot` takes raw env observations, keeps its own frame stacks, and knows the
env options it was judged on, so four lines fly it::

    import uavdqn
    pilot = uavdqn.load_pilot("pretrained:random-city")
    env = pilot.make_env()
    obs, info = env.reset(seed=0)
    while True:
        obs, reward, terminated, truncated, info = env.step(pilot.act(obs))
        if terminated or truncated:
            break

:meth:`Pilot.predict` has Stable-Baselines3's signature, so
``stable_baselines3.common.evaluation.evaluate_policy(pilot, vec_env)`` works on it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from uavdqn.dqn.config import TrainConfig
from uavdqn.dqn.loading import judged_env_kwargs, kept_agent, load_agent
from uavdqn.envs.config import NETWORK_INPUTS, SENSOR_OPTIONS, EnvConfig
from uavdqn.envs.rollout import FrameStacker
from uavdqn.errors import UserError


def sensor_env_kwargs(config: TrainConfig) -> dict[str, Any]:
    """What makes a pilot of ``config`` the UAV it learned to be, from its judged options and
    its env id's defaults (:data:`~uavdqn.envs.config.SENSOR_OPTIONS`: its camera, goal vector
    and step)."""
    own = {**gym.spec(config.env_id).kwargs, **judged_env_kwargs(config)}
    return {k: v for k, v in own.items() if k in SENSOR_OPTIONS}


def pilot_env_kwargs(config: TrainConfig, env_id: str | None = None) -> dict[str, Any]:
    """The options of the env a pilot of ``config`` flies on ``env_id`` (default: its own):
    on its own id, the options it was judged on; on another, only its sensors
    (:func:`sensor_env_kwargs`), so it flies the other env's task with its own eyes."""
    if env_id is None or env_id == config.env_id:
        return judged_env_kwargs(config)
    return sensor_env_kwargs(config)


class NewEyesError(UserError, ValueError):
    """An env option would change what an agent's network reads."""


def _plain(value: Any) -> Any:
    return tuple(_plain(v) for v in value) if isinstance(value, (list, tuple)) else value


def check_overrides(config: TrainConfig, overrides: dict[str, Any], label: str = "--set"
                    ) -> None:
    """Refuse, in one line, an override of :data:`~uavdqn.envs.config.NETWORK_INPUTS` that
    differs from what an agent of ``config`` was trained with: its network would read frames
    or a goal vector of another size (a shape error deep in PyTorch) or of another meaning
    (a silently wrong result). Noise, wind, the flight model and the task stay free."""
    defaults = EnvConfig.options()
    own = {**defaults, **sensor_env_kwargs(config)}
    for key in NETWORK_INPUTS:
        if key in overrides and _plain(overrides[key]) != _plain(own[key]):
            raise NewEyesError(
                f"{label} {key}={overrides[key]!r} changes what this agent's network reads (it "
                f"was trained with {key}={own[key]!r}): leave it out, or train an agent with it")


class Pilot:
    """A trained agent with its frame stacks and the env options it was judged on.

    Attributes:
        agent: the Q-network agent (or ensemble) inside.
        config: the training config it came from.
        source: the checkpoint or ensemble folder it was loaded from.
        env_id: the env it was trained and judged on.
    """

    def __init__(self, agent: Any, config: TrainConfig, source: Path) -> None:
        self.agent, self.config, self.source = agent, config, Path(source)
        self.env_id = config.env_id
        self._stacks: FrameStacker | None = None

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """The options of the env it was judged on."""
        return pilot_env_kwargs(self.config)

    def make_env(self, env_id: str | None = None, num_envs: int | None = None,
                 **overrides: Any) -> gym.Env | gym.vector.VectorEnv:
        """An env to fly: its own (``env_id=None``) with the options it was judged on, or
        another with its sensor options, then ``overrides`` (for instance
        ``dynamics="quadrotor"``). ``num_envs`` makes the native batched vector env."""
        check_overrides(self.config, overrides, label="make_env:")
        kwargs = {**pilot_env_kwargs(self.config, env_id), **overrides}
        env_id = env_id or self.env_id
        if num_envs is None:
            return gym.make(env_id, **kwargs)
        return gym.make_vec(env_id, num_envs=num_envs, **kwargs)

    def reset(self) -> None:
        """Forget the frame stacks: the next observation starts a new episode."""
        self._stacks = None

    def _batch(self, obs: Any) -> tuple[np.ndarray, np.ndarray | None, bool]:
        image = obs["image"] if isinstance(obs, dict) else obs
        goal = obs.get("goal") if isinstance(obs, dict) else None
        image = np.asarray(image)
        if image.ndim not in (3, 4) or image.shape[-1] != 1:
            raise ValueError(f"pilot.act takes this pilot's env observations (H, W, 1) or "
                             f"batches (N, H, W, 1), got an image of shape {image.shape}; "
                             "make the env with pilot.make_env()")
        single = image.ndim == 3
        frames = image[None, ..., 0] if single else image[..., 0]
        if goal is not None:
            goal = np.asarray(goal, dtype=np.float32).reshape(len(frames), -1)
        if self.agent.goal_dim and goal is None:
            raise ValueError("this pilot needs the goal vector: make the env with "
                             "pilot.make_env()")
        return frames, goal, single

    def _stacked(self, frames: np.ndarray, episode_start: np.ndarray | None) -> np.ndarray:
        n = len(frames)
        if self._stacks is None or self._stacks.frames.shape[0] != n or \
                self._stacks.frames.shape[2:] != frames.shape[1:]:
            self._stacks = FrameStacker(n, self.config.frame_stack, frames.shape[1:])
            episode_start = np.ones(n, dtype=bool)
        start = np.zeros(n, dtype=bool) if episode_start is None else \
            np.asarray(episode_start, dtype=bool).reshape(n)
        rest = ~start
        if start.any():
            self._stacks.reset(np.flatnonzero(start), frames[start])
        if rest.any():
            self._stacks.push(np.flatnonzero(rest), frames[rest])
        return self._stacks.frames

    def q_values(self, obs: Any, episode_start: np.ndarray | bool | None = None
                 ) -> np.ndarray:
        """Q-values (A,) of one observation, or (N, A) of a batch; updates the frame
        stacks (``episode_start`` marks observations that begin an episode)."""
        frames, goal, single = self._batch(obs)
        start = None if episode_start is None else np.broadcast_to(
            np.asarray(episode_start, dtype=bool), (len(frames),))
        q = self.agent.q_values(self._stacked(frames, start), goal)
        return q[0] if single else q

    def act(self, obs: Any, episode_start: np.ndarray | bool | None = None
            ) -> int | np.ndarray:
        """The greedy action of one observation (an int), or of a batch (an array). Call
        :meth:`reset` (or pass ``episode_start``) when an episode begins."""
        q = self.q_values(obs, episode_start)
        return int(q.argmax()) if q.ndim == 1 else q.argmax(axis=1)

    def predict(self, observation: Any, state: Any = None,
                episode_start: np.ndarray | None = None, deterministic: bool = True
                ) -> tuple[np.ndarray, None]:
        """Stable-Baselines3's ``predict``: (actions, None) for a batch of observations (or
        one); greedy whatever ``deterministic`` says, as a DQN's evaluation is."""
        q = self.q_values(observation, episode_start)
        return (np.asarray(q.argmax(axis=-1)), None)


def load_pilot(source: str | Path, device: str = "cpu") -> Pilot:
    """A :class:`Pilot` from a run folder (its kept agent, else its latest checkpoint), a
    checkpoint, an ensemble folder or ``pretrained:NAME``."""
    path = kept_agent(str(source))
    agent, config, folder = load_agent(path, device)
    return Pilot(agent, config, folder)
