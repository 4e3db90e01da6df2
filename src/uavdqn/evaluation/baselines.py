"""The baselines every agent is measured against, flown on the same episodes: the planner's
autopilot (:class:`~uavdqn.sim.autopilot.Autopilot`, one per sub-env and city) and uniformly
random actions. Both are :class:`~uavdqn.evaluation.metrics.EnvPolicy` objects for
:func:`~uavdqn.evaluation.metrics.evaluate`."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from uavdqn.evaluation.metrics import EnvPolicy
from uavdqn.sim.actions import NUM_ACTIONS
from uavdqn.sim.autopilot import Autopilot

#: Names accepted by ``uavdqn evaluate --policy`` besides ``agent``.
BASELINES = ("planner", "random")


class PlannerPolicy(EnvPolicy):
    """The autopilot in every sub-env: greedy descent of the planner's cost-to-go, with the
    map and, for the quadrotor, the UAV's whole state (it is a baseline, not a learner: it sees
    the city and the state, the agent sees its camera)."""

    def bind(self, envs: gym.vector.VectorEnv, seed: int) -> None:
        self.envs = envs.unwrapped
        self.pilots: list[tuple[int, Autopilot] | None] = [None] * envs.num_envs

    def act(self, info: dict[str, Any]) -> np.ndarray:
        actions = np.zeros(len(self.pilots), dtype=np.int64)
        for i, city in enumerate(self.envs.cities):
            held = self.pilots[i]
            if held is None or held[0] != id(city):
                held = (id(city), Autopilot(city, self.envs.config.flight))
                self.pilots[i] = held
            if info["steps"][i] == 0:
                held[1].reset()  # a new episode: forget the visited points
            actions[i] = held[1].act(info["position"][i], float(info["yaw"][i]),
                                     self.envs.flight_state(i))
        return actions


class RandomPolicy(EnvPolicy):
    """Uniformly random actions, drawn from the evaluation's seed."""

    def bind(self, envs: gym.vector.VectorEnv, seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.num = envs.num_envs

    def act(self, info: dict[str, Any]) -> np.ndarray:
        return self.rng.integers(0, NUM_ACTIONS, self.num)


def baseline(name: str) -> EnvPolicy:
    """A fresh baseline policy by name (one of :data:`BASELINES`)."""
    if name == "planner":
        return PlannerPolicy()
    if name == "random":
        return RandomPolicy()
    raise ValueError(f"unknown baseline {name!r}; choose one of {list(BASELINES)}")
