"""Videos of flights: what the agent sees beside a chase view, with an overlay.

:func:`fly_episodes` runs a policy (a trained agent, the planner-driven autopilot, or random
actions) for some episodes and returns the frames and trajectories; :func:`write_video` saves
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

from uavdqn.sim.actions import ACTION_NAMES

#: (env, frame stacks (1, stack, H, W), goal or None, info) -> action
ActPolicy = Callable[[gym.Env, np.ndarray, np.ndarray | None, dict], int]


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

    def to_dict(self) -> dict:
        """JSON-ready dict."""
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


def fly_episodes(env: gym.Env, policy: ActPolicy, episodes: int = 1, seed: int | None = 0,
                 frame_stack: int = 4, record_frames: bool = True
                 ) -> tuple[list[np.ndarray], list[Flight]]:
    """Fly ``episodes`` episodes of ``policy`` in ``env`` (render_mode ``rgb_array``).

    Returns the annotated frames (one per step, agent view beside the chase view) and the
    flights.
    """
    from uavdqn.dqn.agent import FrameStacker

    frames: list[np.ndarray] = []
    flights: list[Flight] = []
    for ep in range(episodes):
        obs, info = env.reset(seed=None if seed is None else seed + ep)
        image = obs["image"] if isinstance(obs, dict) else obs
        stacker = FrameStacker(1, frame_stack, image.shape[:2])
        stacker.reset(np.array([0]), image[None, ..., 0])
        flight = Flight(positions=[list(map(float, info["position"]))])
        total = 0.0
        terminated = truncated = False
        last = "start"
        while True:
            if record_frames:
                dist = info["distance_to_goal"]
                lines = [f"episode {ep + 1}  step {info['steps']}  action {last}",
                         f"return {total:+.0f}  distance {dist:.1f} m"]
                if terminated or truncated:
                    lines.append(f"outcome: {flight.outcome}")
                frames.append(overlay(env.render(), lines))
            if terminated or truncated:
                break
            goal = obs["goal"][None] if isinstance(obs, dict) else None
            action = int(policy(env, stacker.frames, goal, info))
            obs, reward, terminated, truncated, info = env.step(action)
            image = obs["image"] if isinstance(obs, dict) else obs
            stacker.push(np.array([0]), image[None, ..., 0])
            total += reward
            last = ACTION_NAMES[action]
            flight.actions.append(action)
            flight.rewards.append(float(reward))
            flight.positions.append(list(map(float, info["position"])))
            if terminated or truncated:
                flight.outcome = info["event"] if terminated else "timeout"
                flight.collided_with = info["collided_with"]
                flight.steps = int(info["steps"])
                flight.path_length = float(info["path_length"])
        flights.append(flight)
    return frames, flights


def write_video(frames: list[np.ndarray], path: str | Path, fps: int = 8) -> Path:
    """Write frames as ``.mp4`` or ``.gif`` (by the suffix), atomically."""
    import imageio.v3 as iio

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise ValueError(f"video path must end in .mp4 or .gif, got {path.name!r}")
    if not frames:
        raise ValueError("no frames to write")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    try:
        stack = np.stack(frames)
        if suffix == ".mp4":
            # even sizes for the H.264 encoder
            stack = stack[:, : stack.shape[1] // 2 * 2, : stack.shape[2] // 2 * 2]
            iio.imwrite(tmp, stack, plugin="FFMPEG", fps=fps, codec="libx264",
                        macro_block_size=1)
        else:
            iio.imwrite(tmp, stack, duration=1000 / fps, loop=0)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path
