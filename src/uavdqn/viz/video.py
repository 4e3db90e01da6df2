"""Videos of flights: what the agent sees beside a chase view, with an overlay.

:func:`fly_episodes` runs a policy (a trained agent, the planner-driven autopilot, or random
actions) for some episodes through the shared rollout loop and returns the frames and
flights; :func:`write_video` saves
frames as MP4 (imageio's ffmpeg plugin: the ffmpeg binary comes with the ``imageio-ffmpeg``
wheel, no system ffmpeg needed) or GIF, atomically.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np

from uavdqn.envs.rollout import Rollout
from uavdqn.fileio import atomic_write_bytes
from uavdqn.sim.actions import ACTION_NAMES
from uavdqn.world.city import City

#: (the 1-env vector env, frame stacks (1, stack, H, W), goal (1, G) or None, its batched
#: info) -> action
ActPolicy = Callable[[gym.vector.VectorEnv, np.ndarray, np.ndarray | None, dict], int]


@dataclass
class Flight:
    """One recorded episode."""

    positions: list[list[float]] = field(default_factory=list)
    actions: list[int] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    outcome: str | None = None
    collided_with: str | None = None
    steps: int = 0
    path_length: float = 0.0
    city: City | None = None
    """The city flown (not part of :meth:`to_dict`)."""

    def to_dict(self) -> dict:
        """JSON-ready dict (without the city)."""
        return {"positions": self.positions, "actions": self.actions, "rewards": self.rewards,
                "outcome": self.outcome, "collided_with": self.collided_with,
                "steps": self.steps, "path_length": self.path_length}


def overlay(frame: np.ndarray, lines: list[str]) -> np.ndarray:
    """Draw text lines on a dark band at the bottom-left of ``frame`` (H, W, 3) uint8."""
    from PIL import Image, ImageDraw

    img = Image.fromarray(frame)
    draw = ImageDraw.Draw(img)
    height = 12 * len(lines) + 6
    draw.rectangle([0, img.height - height, 250, img.height], fill=(0, 0, 0))
    for k, text in enumerate(lines):
        draw.text((5, img.height - height + 3 + 12 * k), text, fill=(255, 255, 255))
    return np.asarray(img)


def fly_episodes(env_id: str, env_kwargs: dict, policy: ActPolicy, episodes: int = 1,
                 seed: int | None = 0, frame_stack: int = 4, record_frames: bool = True
                 ) -> tuple[list[np.ndarray], list[Flight]]:
    """Fly ``episodes`` episodes of ``policy`` in one env of ``env_id`` (episode k reset with
    ``seed + k``), through the same :class:`~uavdqn.envs.rollout.Rollout` as training and
    evaluation.

    Returns the annotated frames (one per step, agent view beside the chase view) and the
    flights, each with the city it flew.
    """
    envs = gym.make_vec(env_id, num_envs=1, render_mode="rgb_array", **env_kwargs)
    rollout = Rollout(envs, frame_stack)
    frames: list[np.ndarray] = []
    flights: list[Flight] = []
    try:
        for ep in range(episodes):
            _, info = rollout.reset(seed=None if seed is None else seed + ep)
            flight = Flight(positions=[list(map(float, info["position"][0]))])
            total, last, ended = 0.0, "start", False
            while True:
                if record_frames:
                    lines = [f"episode {ep + 1}  step {info['steps'][0]}  action {last}",
                             f"return {total:+.0f}  distance {info['distance_to_goal'][0]:.1f} m"]
                    if ended:
                        lines.append(f"outcome: {flight.outcome}")
                    frames.append(overlay(envs.render()[0], lines))
                if ended:
                    break
                action = int(policy(envs, rollout.stacks, rollout.goals, info))
                out = rollout.step(np.array([action]))
                info = out.info
                total += float(out.rewards[0])
                last = ACTION_NAMES[action]
                flight.actions.append(action)
                flight.rewards.append(float(out.rewards[0]))
                flight.positions.append(list(map(float, info["position"][0])))
                ended = bool(out.done[0])
                if ended:
                    flight.outcome = out.outcome(0)
                    flight.collided_with = info["collided_with"][0]
                    flight.steps = int(info["steps"][0])
                    flight.path_length = float(info["path_length"][0])
                    flight.city = envs.unwrapped.cities[0]
            flights.append(flight)
    finally:
        envs.close()
    return frames, flights


def write_video(frames: list[np.ndarray], path: str | Path, fps: int = 8) -> Path:
    """Write frames as ``.mp4`` or ``.gif`` (by the suffix), atomically.

    The video is encoded whole before anything is written at ``path`` (a GIF in memory, an
    MP4 in a temporary folder, read back to check that ffmpeg finished it), so a full disk
    leaves no torn video and an existing one survives."""
    import imageio.v3 as iio

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise ValueError(f"video path must end in .mp4 or .gif, got {path.name!r}")
    if not frames:
        raise ValueError("no frames to write")
    stack = np.stack(frames)
    if suffix == ".gif":
        data = iio.imwrite("<bytes>", stack, extension=".gif", duration=1000 / fps, loop=0)
    else:
        stack = stack[:, : stack.shape[1] // 2 * 2, : stack.shape[2] // 2 * 2]  # H.264: even
        with tempfile.TemporaryDirectory(prefix="uavdqn-video-") as folder:
            tmp = os.path.join(folder, "video.mp4")
            iio.imwrite(tmp, stack, plugin="FFMPEG", fps=fps, codec="libx264",
                        macro_block_size=1)
            try:  # imageio does not check ffmpeg's exit: an unfinished file does not open
                iio.improps(tmp, plugin="FFMPEG")
            except Exception as err:
                raise OSError(f"ffmpeg could not finish the video in {folder} (is that disk "
                              f"full?): {err}".splitlines()[0]) from None
            with open(tmp, "rb") as fh:
                data = fh.read()
    atomic_write_bytes(path, data)
    return path
