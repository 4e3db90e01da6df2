"""``UAVCityEnv``: one UAV, the Gymnasium ``Env`` face of the flight task.

Example:
    >>> import gymnasium as gym
    >>> import uavdqn  # registers the environments
    >>> env = gym.make("uavdqn/TinyCity-v0")
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, sorted(info)
    ((84, 84, 1), ['distance_to_goal', 'path_length', 'position', 'steps', 'yaw'])
    >>> obs, reward, terminated, truncated, info = env.step(1)  # forward
    >>> info["event"], reward
    ('closer', 1.0)
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from uavdqn.envs.config import EnvConfig
from uavdqn.envs.task import CityTask
from uavdqn.sim.actions import ACTION_NAMES, NUM_ACTIONS, Action
from uavdqn.sim.core import QuadrotorState
from uavdqn.world.city import City

#: Keyboard keys of :meth:`UAVCityEnv.get_keys_to_action` (no key pressed is ``play``'s
#: ``noop``, 0, which is hover).
KEYS_TO_ACTION: dict[tuple[str, ...], int] = {
    ("w",): int(Action.FORWARD), ("s",): int(Action.BACKWARD),
    ("a",): int(Action.LEFT), ("d",): int(Action.RIGHT), ("r",): int(Action.UP),
    ("f",): int(Action.DOWN), ("e",): int(Action.YAW_CW), ("q",): int(Action.YAW_CCW)}


class UAVCityEnv(gym.Env):
    """A UAV flying from the start to the destination through a 3D city.

    The class docstring is the contract (in the manner of Gymnasium's ``CartPole``).

    ## Action space
    ``Discrete(9)``: 0 hover, 1 forward, 2 backward, 3 left, 4 right, 5 up, 6 down, 7 yaw
    clockwise (seen from above), 8 yaw counter-clockwise. Moves are in the body frame: one step
    covers ``speed * control_period`` horizontally (3 m by default), ``climb_speed *
    control_period`` vertically, or turns by ``yaw_step_deg``.

    ## Observation space
    The UAV's camera, ``Box(0, 255, (height, width, C), uint8)``: ``gray`` (C = 1, the
    default, 84x84), ``rgb`` (C = 3), ``nearness`` or ``inverse_depth`` (C = 1, depth as
    bytes, linear or inverse); ``depth`` is a
    float32 box in metres. With ``goal_vector=True`` a ``Dict`` with ``image`` and ``goal``
    (distance m, sin and cos of the bearing relative to the heading, height difference m).

    ## Rewards
    The paper's Table 1 per step: closer to the destination +1, farther -2, a collision -20,
    the destination +20; a step that changes the distance by less than ``idle_tolerance`` is
    idle (``reward_idle``, 0). ``progress="path"`` measures closer/farther on the planner's
    remaining path length instead of the straight distance; ``reward_shaping="difference"`` pays
    a closer or farther step ``reward_closer`` times the distance gained in steps instead.

    ## Starting state
    The city's start pose (``route="fixed"``, the paper), optionally jittered
    (``start_jitter``, ``yaw_jitter_deg``) or on the planner's path (``start_on_path``); a new
    city or route per episode for ``difficulty`` / ``route="random"``. Draws come from the
    seed given to :meth:`reset`.

    ## Episode end
    Terminated on a collision (building, tree, ground, ceiling, map boundary) or at the
    destination (its sphere reached anywhere along the step); truncated at ``max_steps``.

    ## Info
    ``position``, ``yaw``, ``distance_to_goal``, ``steps``, ``path_length`` on every reset and
    step; ``event`` and ``collided_with`` on every step.

    ## Arguments
    ``render_mode``: None or ``"rgb_array"`` (the agent's view beside a chase view); any
    :class:`~uavdqn.envs.config.EnvConfig` field as a keyword.

    ## Version history
    - v0: the paper's task, random cities, the tiny city (uavdqn 0.1); 0.2 added the
      ``nearness`` and ``inverse_depth`` observations and ``progress="path"``.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of "
                             f"{self.metadata['render_modes']}, got {render_mode!r}")
        self.config = EnvConfig.from_kwargs(**kwargs)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": self.config.render_fps}
        self._task = CityTask(1, self.config)
        self.observation_space = self._task.observation_space
        self.action_space = spaces.Discrete(NUM_ACTIONS)
        self._last_obs: Any = None
        self._ended = False

    def flight_state(self) -> QuadrotorState | None:
        """The quadrotor's state (for planners that know it), or None when the UAV is not a
        quadrotor."""
        return self._task.sim.snapshot(0)

    @property
    def city(self) -> City:
        """The city of the current episode (a random-city env has none before ``reset()``)."""
        return self._task.city(0)

    def _obs(self) -> Any:
        obs = self._task.observe()
        if isinstance(obs, dict):
            return {k: v[0] for k, v in obs.items()}
        return obs[0]

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode at the start point (or a freshly drawn city/route)."""
        super().reset(seed=seed)
        self._task.reset(np.array([0]), [self.np_random])
        self._last_obs = self._obs()
        self._ended = False
        return self._last_obs, self._task.state_info(0)

    def step(self, action):
        """Apply one of the nine actions for one control period."""
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an integer in 0..{NUM_ACTIONS - 1}, got {action!r}")
        if self._last_obs is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        if self._ended:
            raise gym.error.ResetNeeded("the episode has ended (terminated or truncated): call "
                                        "reset() before stepping again")
        result, truncated = self._task.step(np.array([int(action)]))
        self._ended = bool(result.terminated[0] or truncated[0])
        self._last_obs = self._obs()
        return (self._last_obs, float(result.rewards[0]), bool(result.terminated[0]),
                bool(truncated[0]), self._task.step_info(0, result))

    def get_action_meanings(self) -> list[str]:
        """The names of the 9 actions, in index order (as ALE envs offer)."""
        return list(ACTION_NAMES)

    def close(self) -> None:
        """Stop the city workers, if any (``city_workers``)."""
        self._task.close()

    def get_keys_to_action(self) -> dict[tuple[str, ...], int]:
        """Keys for ``gymnasium.utils.play.play``: w/s forward/backward, a/d left/right,
        r/f up/down, e/q yaw clockwise/counter-clockwise; no key hovers (``play``'s default
        ``noop=0``)."""
        return dict(KEYS_TO_ACTION)

    def render(self) -> np.ndarray | None:
        """``rgb_array``: the agent's view scaled up beside a chase view of the UAV."""
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode; pass render_mode='rgb_array'")
            return None
        if self._last_obs is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        image = self._last_obs["image"] if isinstance(self._last_obs, dict) else self._last_obs
        return self._task.render_frame(0, image)
