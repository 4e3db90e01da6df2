"""Stable-Baselines3 on the native batched env: an SB3 ``VecEnv`` over one
:class:`~uavdqn.envs.UAVVectorEnv`, so SB3's PPO, DQN and wrappers (``VecFrameStack``,
``VecMonitor``) step and render all N UAVs in one call, as uavdqn's own trainer does.

What ``gymnasium.make_vec`` returns is a Gymnasium ``VectorEnv``, which SB3 does not take;
``make_vec_env`` would build N separate single envs instead and lose the batching. Stable-
Baselines3 is an optional dependency (the ``test`` extra installs it).

Example:
    >>> import uavdqn
    >>> from stable_baselines3.common.vec_env import VecFrameStack
    >>> venv = VecFrameStack(uavdqn.make_sb3_vec_env("uavdqn/TinyCity-v0", 4, width=42,
    ...                                             height=42), n_stack=4)
    >>> venv.reset().shape
    (4, 42, 42, 4)
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

try:
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError("uavdqn.make_sb3_vec_env needs Stable-Baselines3: pip install "
                      "stable-baselines3 (or uavdqn's test extra)") from exc


class SB3VecEnv(VecEnv):
    """SB3's ``VecEnv`` interface over a uavdqn vector env in ``same_step`` autoreset mode:
    a finished sub-env is reset within the step, its last observation goes to
    ``infos[i]["terminal_observation"]`` and a time-limit end sets
    ``infos[i]["TimeLimit.truncated"]``, as SB3's own vector envs do. Each finished episode's
    return, length and time also go to ``infos[i]["episode"]`` (``{"r", "l", "t"}``, as SB3's
    ``Monitor`` writes them), so SB3 logs episode rewards and ``evaluate_policy`` counts
    episodes. ``render_mode="rgb_array"`` renders every sub-env (``VecVideoRecorder``)."""

    def __init__(self, env_id: str, num_envs: int, **options: Any) -> None:
        self.venv = gym.make_vec(env_id, num_envs=num_envs, autoreset_mode="same_step",
                                 **options)
        self.render_mode = options.get("render_mode")
        super().__init__(num_envs, self.venv.single_observation_space,
                         self.venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._seed: int | None = None
        self._returns = np.zeros(num_envs)
        self._lengths = np.zeros(num_envs, dtype=np.int64)
        self._t0 = time.time()

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed the next reset: sub-env i gets ``seed + i``."""
        self._seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def reset(self):
        """Reset every sub-env (seeded once by :meth:`seed`)."""
        obs, _ = self.venv.reset(seed=self._seed)
        self._seed = None
        self._returns[:] = 0.0
        self._lengths[:] = 0
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Store the actions for :meth:`step_wait`."""
        self._actions = np.asarray(actions, dtype=np.int64).reshape(self.num_envs)

    def step_wait(self):
        """Step all UAVs in one call; (obs, rewards, dones, infos) in SB3's layout."""
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        self._returns += rewards
        self._lengths += 1
        infos: list[dict[str, Any]] = []
        for i in range(self.num_envs):
            item = {k: v[i] for k, v in info.items()
                    if not k.startswith("_") and k not in ("final_obs", "final_info")
                    and info.get(f"_{k}", np.ones(self.num_envs, bool))[i]}
            if dones[i]:
                item["terminal_observation"] = info["final_obs"][i]
                item["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                final = info["final_info"]
                item.update({k: v[i] for k, v in final.items()
                             if not k.startswith("_") and final[f"_{k}"][i]})
                item["episode"] = {"r": float(self._returns[i]), "l": int(self._lengths[i]),
                                   "t": round(time.time() - self._t0, 6)}
                self._returns[i], self._lengths[i] = 0.0, 0
            infos.append(item)
        return obs, rewards.astype(np.float32), dones, infos

    def get_images(self) -> Sequence[np.ndarray | None]:
        """One ``rgb_array`` picture per sub-env (own view beside a chase view); SB3's
        ``render()`` tiles them."""
        images = self.venv.render()
        return list(images) if images is not None else [None] * self.num_envs

    def close(self) -> None:
        """Close the native env."""
        self.venv.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        """An attribute of the native env, once per sub-env asked for."""
        return [getattr(self.venv.unwrapped, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        """Set an attribute of the native env (shared by all sub-envs)."""
        setattr(self.venv.unwrapped, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs
                   ) -> list[Any]:
        """Call a method of the native env, once per sub-env asked for."""
        method = getattr(self.venv.unwrapped, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        """No Gymnasium wrappers sit inside the native env; SB3's ``Monitor`` counts as one,
        since this env records its episode statistics (``evaluate_policy`` then reads them)."""
        return [wrapper_class is Monitor] * len(self._indices(indices))

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)


def make_sb3_vec_env(env_id: str, num_envs: int = 8, **options: Any) -> SB3VecEnv:
    """An SB3 ``VecEnv`` of ``num_envs`` UAVs over one native batched env of ``env_id``;
    ``options`` are the env's keywords (``width=42``, ``difficulty="hard"``, ...)."""
    return SB3VecEnv(env_id, num_envs, **options)
