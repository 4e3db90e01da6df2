"""The batched flight simulator: N UAVs, one ``step(actions)`` for all.

State lives in arrays over the N UAVs (position, yaw, velocity, wind, step count, scene index;
for the quadrotor also attitude, body rates, rotor speeds, the controller's state and each
UAV's airframe and steady wind). A step proposes each UAV's motion (:mod:`uavdqn.sim.dynamics`;
for the quadrotor the path integrated by :mod:`uavdqn.sim.quadrotor`), sweeps the sphere along
it against its city (:mod:`uavdqn.world.sweep`), stops a colliding UAV at its last clear point,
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

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uavdqn.sim.actions import YAW_SIGN
from uavdqn.sim.airframe import PLANT
from uavdqn.sim.config import FlightConfig, RewardConfig
from uavdqn.sim.dynamics import propose_motion, set_point_velocity
from uavdqn.sim.prevention import limit_set_points, measured_wind
from uavdqn.sim.quadrotor import fly_quadrotors, headings, hover_state
from uavdqn.sim.reward import EVENT_COLLISION, EVENT_DESTINATION, classify_steps, rewards_for
from uavdqn.world.scene import SceneBatch
from uavdqn.world.sweep import HIT_NONE, segment_point_distance, sweep, sweep_path


@dataclass(frozen=True)
class QuadrotorState:
    """One quadrotor's whole flight state (what the autopilot, which knows the state, plans
    from): each array as :class:`FlightSim` holds it for that UAV, copied."""

    position: np.ndarray
    velocity: np.ndarray
    attitude: np.ndarray
    rates: np.ndarray
    rotor_speeds: np.ndarray
    integrator: np.ndarray
    yaw_setpoint: float
    plant: np.ndarray
    wind: np.ndarray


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


#: The gusts' strength on each world axis relative to ``wind_gust_std``: vertical gusts near
#: the ground are weaker than horizontal ones (the low-altitude turbulence model of
#: MIL-F-8785C has the vertical intensity at about half the horizontal one).
GUST_AXES = np.array([1.0, 1.0, 0.5])


class FlightSim:
    """N UAVs flying in a :class:`SceneBatch`; UAV i flies scene ``scene_of[i]``.

    For the quadrotor, ``path[i]`` holds the (substeps + 1, 3) positions UAV i passed through
    in its last control period, as integrated; a collision stops it at the first point of
    that path where the swept sphere touches something (its ``position``).
    """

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
        if self.flight.dynamics == "quadrotor":
            self._init_quadrotor()

    def _init_quadrotor(self) -> None:
        n, cfg = self.num_uavs, self.flight
        self.nominal = cfg.airframe.row()
        self.gains = cfg.controller.row()
        self.plant = np.tile(self.nominal, (n, 1))
        self.steady_wind = np.tile(np.array(cfg.steady_wind), (n, 1))
        self.gust_std = np.full(n, cfg.wind_gust_std)
        self.attitude = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        self.rates = np.zeros((n, 3))
        self.rotor_speeds = np.zeros((n, 4))
        self.integrator = np.zeros((n, 3))
        self.yaw_setpoint = np.zeros(n)
        self.path = np.zeros((n, cfg.substeps + 1, 3))

    def set_conditions(self, indices: Sequence[int], plant: np.ndarray, steady_wind: np.ndarray,
                       gust_std: np.ndarray) -> None:
        """Give quadrotors ``indices`` their airframe rows (M, fields), steady winds (M, 3) and
        gust strengths (M,) (:func:`uavdqn.sim.dynamics.draw_conditions`); call before
        :meth:`reset`, which starts them hovering steadily in that wind."""
        idx = np.asarray(indices, dtype=np.int64)
        self.plant[idx] = plant
        self.steady_wind[idx] = steady_wind
        self.gust_std[idx] = gust_std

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
        if self.flight.dynamics == "quadrotor":
            self.rates[idx] = 0.0
            self.yaw_setpoint[idx] = self.yaw[idx]
            for i in idx:
                self.rotor_speeds[i], self.integrator[i], self.attitude[i] = hover_state(
                    self.plant[i], self.nominal, self.gains, self.steady_wind[i],
                    self.yaw[i])

    def snapshot(self, i: int) -> QuadrotorState | None:
        """UAV i's quadrotor state (the wind is its current one, steady plus gust), or None
        for the kinematic and inertial models."""
        if self.flight.dynamics != "quadrotor":
            return None
        return QuadrotorState(
            self.position[i].copy(), self.velocity[i].copy(), self.attitude[i].copy(),
            self.rates[i].copy(), self.rotor_speeds[i].copy(), self.integrator[i].copy(),
            float(self.yaw_setpoint[i]), self.plant[i].copy(),
            self.steady_wind[i] + self.wind[i])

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
        if self.flight.dynamics == "quadrotor":
            end, hit, travelled, arrived = self._fly_quadrotors(
                idx, actions[idx], None if rngs is None else [rngs[i] for i in idx])
            return self._score(result, idx, start, end, hit, travelled, arrived, d_before)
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
        dest = self.scene.dest[scene_of]
        arrived = segment_point_distance(start, end, np.ascontiguousarray(dest[:, :3])) \
            <= dest[:, 3]
        return self._score(result, idx, start, end, hit, np.linalg.norm(end - start, axis=1),
                           arrived, d_before)

    def _fly_quadrotors(self, idx: np.ndarray, actions: np.ndarray,
                        rngs: Sequence[np.random.Generator] | None):
        """Integrate quadrotors ``idx`` through one control period and sweep their paths;
        returns (end, hit, travelled, arrived) and leaves their state at the end point."""
        cfg = self.flight
        state = [np.ascontiguousarray(a[idx]) for a in (
            self.position, self.velocity, self.attitude, self.rates, self.rotor_speeds,
            self.integrator, self.yaw_setpoint)]
        v_cmd = set_point_velocity(actions, self.yaw[idx], cfg)
        yaw_rate = YAW_SIGN[actions] * cfg.yaw_step / cfg.control_period
        if cfg.collision_prevention > 0:
            wind = measured_wind(state[1], self.steady_wind[idx] + self.wind[idx],
                                 self.plant[idx, PLANT["drag"]] / self.nominal[PLANT["drag"]])
            v_cmd = limit_set_points(self.scene, state, v_cmd, yaw_rate, wind,
                                     self.scene_of[idx], self.nominal, self.gains, cfg)
        gust0 = self.wind[idx]
        gust1 = gust0
        if cfg.wind_gust_std > 0:
            if rngs is None or len(rngs) != len(idx):
                raise ValueError("stochastic dynamics need one random generator per UAV")
            decay = math.exp(-cfg.control_period / cfg.wind_gust_tau)
            noise = np.stack([r.standard_normal(3) for r in rngs]) * GUST_AXES
            gust1 = gust0 * decay + (self.gust_std[idx, None] * math.sqrt(1 - decay * decay)
                                     * noise)
        steady = self.steady_wind[idx]
        every = len(idx) == self.num_uavs  # then the kernel writes each row in place
        path = self.path if every else np.empty((len(idx), cfg.substeps + 1, 3))
        fly_quadrotors(*state, v_cmd, yaw_rate, steady + gust0, steady + gust1,
                       np.ascontiguousarray(self.plant[idx]), self.nominal, self.gains,
                       1.0 / cfg.physics_hz, cfg.substeps, path)
        dest = self.scene.dest[self.scene_of[idx]]
        end, hit, _, travelled, nearest = sweep_path(
            self.scene, path, cfg.radius, self.scene_of[idx], dest[:, :3],
            cfg.collision_min_step)
        for array, value in zip((self.position, self.velocity, self.attitude, self.rates,
                                 self.rotor_speeds, self.integrator, self.yaw_setpoint), state):
            array[idx] = value
        self.wind[idx] = gust1
        if not every:
            self.path[idx] = path
        self.position[idx] = end
        collided = hit != HIT_NONE
        self.velocity[idx[collided]] = 0.0
        self.yaw[idx] = headings(self.attitude[idx])
        return end, hit, travelled, nearest <= dest[:, 3]

    def _score(self, result: StepResult, idx: np.ndarray, start: np.ndarray, end: np.ndarray,
               hit: np.ndarray, travelled: np.ndarray, arrived: np.ndarray,
               d_before: np.ndarray) -> StepResult:
        """Fill ``result`` for UAVs ``idx`` that flew from ``start`` to ``end``."""
        collided = hit != HIT_NONE
        self.steps[idx] += 1
        dest = self.scene.dest[self.scene_of[idx]]
        d_after = np.linalg.norm(end - dest[:, :3], axis=1)
        events = classify_steps(d_before, d_after, collided, arrived,
                                self.reward.idle_tolerance)
        result.events[idx] = events
        result.hit[idx] = np.where(events == EVENT_COLLISION, hit, HIT_NONE)
        result.rewards[idx] = rewards_for(events, self.reward, d_before, d_after,
                                          self.flight.step_length)
        result.distance[idx] = d_after
        result.terminated[idx] = (events == EVENT_COLLISION) | (events == EVENT_DESTINATION)
        result.travelled[idx] = travelled
        return result
