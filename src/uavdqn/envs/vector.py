"""``UAVVectorEnv``: N UAVs in one native batched env (one render call for all N cameras).

``gymnasium.make_vec(id, num_envs=N)`` returns this class. Sub-env i behaves exactly like a
single :class:`~uavdqn.envs.UAVCityEnv` reset with seed ``seed + i``.

Autoreset (``metadata["autoreset_mode"]``): ``NEXT_STEP`` by default, Gymnasium's default. The
step after a sub-env terminates or truncates ignores that sub-env's action and resets it: it
returns the first observation of the new episode with reward 0, ``terminated`` and
``truncated`` False, and that sub-env's info holds only the reset keys (no ``event``). So a
learner must not store that step as a transition. ``SAME_STEP`` (pass
``autoreset_mode="same_step"``) resets in the same step instead and puts the last observation
and info in ``info["final_obs"]`` and ``info["final_info"]``, laid out as Gymnasium's own
sync and async vector envs lay them out (``final_info`` is itself a vector info dict).

Example:
    >>> import gymnasium as gym
    >>> import uavdqn
    >>> envs = gym.make_vec("uavdqn/TinyCity-v0", num_envs=4)
    >>> obs, infos = envs.reset(seed=0)
    >>> obs.shape
    (4, 84, 84, 1)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from uavdqn.envs.config import EnvConfig
from uavdqn.envs.task import CityTask
from uavdqn.sim.actions import ACTION_NAMES, NUM_ACTIONS
from uavdqn.sim.core import QuadrotorState
from uavdqn.sim.reward import EVENT_NAMES
from uavdqn.world.city import City
from uavdqn.world.sweep import HIT_NAMES

_STEP_KEYS = ("event", "collided_with")
_EVENT_NAMES = np.array(EVENT_NAMES, dtype=object)
_HIT_NAMES = np.array(HIT_NAMES, dtype=object)
_STATE_KEYS = ("position", "yaw", "distance_to_goal", "steps", "path_length")
_AUTORESET_NAMES = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP,
                    "NextStep": AutoresetMode.NEXT_STEP, "SameStep": AutoresetMode.SAME_STEP}


class UAVVectorEnv(VectorEnv):
    """N UAVs flying the same task, stepped and rendered together.

    Args:
        num_envs: number of UAVs.
        render_mode: None or ``"rgb_array"`` (a tuple of N pictures).
        autoreset_mode: ``next_step`` (default) or ``same_step``.
        max_episode_steps: the step limit when ``max_steps`` is not given (``gymnasium.make_vec``
            passes the id's limit).
        **kwargs: any :class:`~uavdqn.envs.config.EnvConfig` field.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 2,
                                "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, render_mode: str | None = None,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 max_episode_steps: int | None = None, **kwargs: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        mode = _AUTORESET_NAMES.get(autoreset_mode, autoreset_mode)
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError("autoreset_mode must be 'next_step' or 'same_step' (or the "
                             f"AutoresetMode members), got {autoreset_mode!r}")
        if kwargs.get("max_steps") is None and max_episode_steps is not None:
            kwargs["max_steps"] = max_episode_steps  # the id's limit, which make_vec passes
        self.config = EnvConfig.from_kwargs(**kwargs)
        self.num_envs = num_envs
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "autoreset_mode": mode,
                         "render_fps": self.config.render_fps}
        self._task = CityTask(num_envs, self.config)
        self.single_observation_space = self._task.observation_space
        self.single_action_space = spaces.Discrete(NUM_ACTIONS)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._needs_reset = np.zeros(num_envs, dtype=bool)
        self._last_obs: Any = None

    @property
    def cities(self) -> list[City]:
        """The current city of each sub-env (a random-city env has none before ``reset()``)."""
        return [self._task.city(i) for i in range(self.num_envs)]

    def flight_state(self, i: int = 0) -> QuadrotorState | None:
        """Sub-env i's quadrotor state (for planners that know it), or None when the UAV is
        not a quadrotor."""
        return self._task.sim.snapshot(i)

    @property
    def city(self) -> City:
        """The current city of sub-env 0."""
        return self._task.city(0)

    def get_action_meanings(self) -> list[str]:
        """The names of the 9 actions, in index order (as ALE envs offer)."""
        return list(ACTION_NAMES)

    def close_extras(self, **kwargs: Any) -> None:
        """Stop the city workers, if any (``city_workers``)."""
        self._task.close()

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None):
        """Reset all sub-envs (or those in ``options["reset_mask"]``).

        ``seed`` is an int (sub-env i gets ``seed + i``) or a list with one seed per sub-env.
        """
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed list must have num_envs = {n} entries, got {len(seeds)}")
        mask = np.ones(n, dtype=bool)
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], dtype=bool)
            if mask.shape != (n,):
                raise ValueError(f"reset_mask must be a bool array of shape ({n},)")
        idx = np.flatnonzero(mask)
        first = self._last_obs is None
        rngs = [seeding.np_random(seeds[i])[0] if (seeds[i] is not None or first) else None
                for i in idx]
        self._task.reset(idx, rngs)
        self._needs_reset[idx] = False
        self._last_obs = self._task.observe()
        return self._last_obs, self._infos(None, mask)

    def step(self, actions):
        """Step all sub-envs with a batch of N actions."""
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs,) or not np.issubdtype(actions.dtype, np.integer) \
                or actions.min() < 0 or actions.max() >= NUM_ACTIONS:
            raise ValueError(f"actions must be {self.num_envs} integers in 0..{NUM_ACTIONS - 1}, "
                             f"got {actions!r}")
        if self._last_obs is None:
            raise ResetNeeded("call reset() before step()")
        resetting = self._needs_reset.copy()
        if resetting.any():
            self._task.reset(np.flatnonzero(resetting))
        result, truncated = self._task.step(actions, active=~resetting)
        terminated = result.terminated
        done = terminated | truncated
        if self.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP:
            self._last_obs = self._task.observe()
            infos = self._infos(result, ~resetting)
            self._needs_reset = done
        else:
            final_obs = self._task.observe() if done.any() else None
            infos = self._infos(result, ~resetting)
            if done.any():
                infos = self._add_final(infos, final_obs, result, done)
                self._task.reset(np.flatnonzero(done))
                # a reset sub-env's info is its reset info (new state, no step keys), as in
                # Gymnasium's own vector envs
                fresh = self._infos(None, None)
                for key in _STATE_KEYS:
                    infos[key] = fresh[key]
                for key in _STEP_KEYS:
                    infos[f"_{key}"] = infos[f"_{key}"] & ~done
                    if not infos[f"_{key}"].any():
                        del infos[key], infos[f"_{key}"]
            self._last_obs = self._task.observe()
        return (self._last_obs, result.rewards.copy(), terminated.copy(), truncated.copy(),
                infos)

    def _infos(self, result, stepped: np.ndarray | None) -> dict[str, Any]:
        """Gymnasium's vector info layout: one array per key and a ``_key`` mask."""
        n = self.num_envs
        infos: dict[str, Any] = {}
        for key, value in self._task.state_arrays().items():
            infos[key] = value
            infos[f"_{key}"] = np.ones(n, dtype=bool)
        if result is not None and stepped is not None:
            for key, names, codes in (("event", _EVENT_NAMES, result.events),
                                      ("collided_with", _HIT_NAMES, result.hit)):
                infos[key] = np.where(stepped, names[codes], None)
                infos[f"_{key}"] = stepped.copy()
        return infos

    def _add_final(self, infos, final_obs, result, done):
        """Gymnasium's same-step layout: ``final_obs`` an object array of the last
        observations, ``final_info`` the last infos in the vector layout (a dict of arrays with
        ``_key`` masks), each with its ``_final_*`` mask."""
        if isinstance(final_obs, dict):
            obs = np.empty(self.num_envs, dtype=object)
            for i in range(self.num_envs):
                obs[i] = {k: v[i] for k, v in final_obs.items()} if done[i] else None
        else:
            obs = np.empty(self.num_envs, dtype=object)
            for i in range(self.num_envs):
                obs[i] = final_obs[i] if done[i] else None
        finals = self._infos(result, done)
        for key in list(finals):
            if key.startswith("_"):
                finals[key] = finals[key] & done
        infos["final_obs"] = obs
        infos["_final_obs"] = done.copy()
        infos["final_info"] = finals
        infos["_final_info"] = done.copy()
        return infos

    def render(self) -> tuple[np.ndarray, ...] | None:
        """``rgb_array``: one picture per sub-env (own view beside a chase view)."""
        if self.render_mode is None or self._last_obs is None:
            return None
        images = self._last_obs["image"] if isinstance(self._last_obs, dict) else self._last_obs
        return tuple(self._task.render_frame(i, images[i]) for i in range(self.num_envs))
