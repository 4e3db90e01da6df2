"""The batched flight simulator: N UAVs, one ``step(actions)`` for all.

State lives in arrays over the N UAVs (position, yaw, velocity, wind, step count, scene index).
A step proposes each UAV's motion (:mod:`uavdqn.sim.dynamics`), sweeps the sphere along it
against its city (:mod:`uavdqn.world.sweep`), stops a colliding UAV at its last clear point,
detects arrival anywhere along the clear part of the motion, and scores the step with the reward
table (:mod:`uavdqn.sim.reward`). A single UAV is the case N = 1.

Example:
    >>> import numpy as np
    >>> from uavdqn import City
    >>> from uavdqn.sim import FlightSim
    >>> from uavdqn.world import SceneBatch
    >>> city = City.preset("tiny")
    >>> sim = FlightSim(1, SceneBatch.from_city(city))
    >>> sim.reset([0], [city.start.position], [0.0])
    >>> out = sim.step(np.array([1]))   # forward, towards the destination
    >>> out.events.tolist(), out.rewards.tolist()
    ([0], [1.0])
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uavdqn.sim.config import FlightConfig, RewardConfig
from uavdqn.sim.dynamics import propose_motion
from uavdqn.sim.reward import EVENT_COLLISION, EVENT_DESTINATION, classify_steps, rewards_for
from uavdqn.world.scene import SceneBatch
from uavdqn.world.sweep import HIT_NONE, segment_point_distance, sweep


@dataclass
class StepResult:
    """What one batched step produced, one entry per UAV.

    Attributes:
        rewards: float64 rewards from the reward table.
        events: event codes (:data:`uavdqn.sim.reward.EVENT_NAMES`), -1 for inactive UAVs.
        hit: ``collided_with`` codes (:data:`uavdqn.world.sweep.HIT_NAMES`), 0 for none.
        distance: distance to the destination centre after the step (m).
        terminated: collision or destination.
        travelled: path length flown this step (m).
    """

    rewards: np.ndarray
    events: np.ndarray
    hit: np.ndarray
    distance: np.ndarray
    terminated: np.ndarray
    travelled: np.ndarray


class FlightSim:
    """N UAVs flying in a :class:`SceneBatch`; UAV i flies scene ``scene_of[i]``."""

    def __init__(self, num_uavs: int, scene: SceneBatch, flight: FlightConfig | None = None,
                 reward: RewardConfig | None = None) -> None:
        if num_uavs < 1:
            raise ValueError(f"num_uavs must be at least 1, got {num_uavs}")
        self.num_uavs = num_uavs
        self.flight = flight or FlightConfig()
        self.reward = reward or RewardConfig()
        self.scene = scene
        self.position = np.zeros((num_uavs, 3))
        self.yaw = np.zeros(num_uavs)
        self.velocity = np.zeros((num_uavs, 3))
        self.wind = np.zeros((num_uavs, 3))
        self.steps = np.zeros(num_uavs, dtype=np.int64)
        self.scene_of = np.zeros(num_uavs, dtype=np.int64)

    def set_scene(self, scene: SceneBatch) -> None:
        """Replace the scene batch (for example after some UAVs got new cities)."""
        self.scene = scene

    def reset(self, indices: Sequence[int], positions, yaws,
              scene_of: Sequence[int] | None = None) -> None:
        """Put UAVs ``indices`` at ``positions`` (M, 3) with ``yaws`` (rad), at rest."""
        idx = np.asarray(indices, dtype=np.int64)
        self.position[idx] = np.asarray(positions, dtype=np.float64).reshape(len(idx), 3)
        self.yaw[idx] = np.asarray(yaws, dtype=np.float64)
        self.velocity[idx] = 0.0
        self.wind[idx] = 0.0
        self.steps[idx] = 0
        if scene_of is not None:
            self.scene_of[idx] = np.asarray(scene_of, dtype=np.int64)

    def distance_to_goal(self) -> np.ndarray:
        """Distance (m) of each UAV to its destination centre."""
        return np.linalg.norm(self.position - self.scene.dest[self.scene_of, :3], axis=1)

    def step(self, actions: np.ndarray, rngs: Sequence[np.random.Generator] | None = None,
             active: np.ndarray | None = None) -> StepResult:
        """Advance the UAVs by one control period.

        Args:
            actions: (N,) integer actions in 0..8.
            rngs: per-UAV generators, needed only for stochastic dynamics.
            active: optional (N,) bool mask; inactive UAVs do not move, draw no random
                numbers and get zeros in the result (a vector env's autoreset step).
        """
        actions = np.asarray(actions, dtype=np.int64).reshape(self.num_uavs)
        n = self.num_uavs
        idx = np.arange(n) if active is None else np.flatnonzero(active)
        result = StepResult(rewards=np.zeros(n), events=np.full(n, -1, dtype=np.int64),
                            hit=np.zeros(n, dtype=np.int64), distance=self.distance_to_goal(),
                            terminated=np.zeros(n, dtype=bool), travelled=np.zeros(n))
        if len(idx) == 0:
            return result
        scene_of = self.scene_of[idx]
        start = self.position[idx]
        d_before = result.distance[idx]
        velocity, wind = self.velocity[idx], self.wind[idx]
        target, new_yaw = propose_motion(
            start, velocity, wind, self.yaw[idx], actions[idx], self.flight,
            None if rngs is None else [rngs[i] for i in idx])
        frac, hit, _ = sweep(self.scene, start, target, self.flight.radius, scene_of,
                             self.flight.collision_min_step)
        end = start + (target - start) * frac[:, None]
        collided = hit != HIT_NONE
        velocity[collided] = 0.0
        self.velocity[idx], self.wind[idx] = velocity, wind
        self.position[idx] = end
        self.yaw[idx] = new_yaw
        self.steps[idx] += 1
        dest = self.scene.dest[scene_of]
        arrived = segment_point_distance(start, end, np.ascontiguousarray(dest[:, :3])) \
            <= dest[:, 3]
        d_after = np.linalg.norm(end - dest[:, :3], axis=1)
        events = classify_steps(d_before, d_after, collided, arrived,
                                self.reward.idle_tolerance)
        result.events[idx] = events
        result.hit[idx] = np.where(events == EVENT_COLLISION, hit, HIT_NONE)
        result.rewards[idx] = rewards_for(events, self.reward, d_before, d_after,
                                          self.flight.step_length)
        result.distance[idx] = d_after
        result.terminated[idx] = (events == EVENT_COLLISION) | (events == EVENT_DESTINATION)
        result.travelled[idx] = np.linalg.norm(end - start, axis=1)
        return result
