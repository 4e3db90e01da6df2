"""Flight dynamics: where each UAV wants to be after one control period.

``kinematic`` (the default, and the paper's behaviour) moves exactly one step length along the
action's body-frame direction, or turns one yaw step. ``inertial`` treats the action as a
velocity set-point that the UAV tracks with a first-order lag under an acceleration limit; wind
gusts (an Ornstein-Uhlenbeck process per UAV) and position noise can be added. ``quadrotor``
hands the same set-points to the flight controller of :mod:`uavdqn.sim.quadrotor`; this module
draws each episode's airframe and wind for it. Collisions are not handled here: the simulator
sweeps the proposed motion afterwards.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from uavdqn.sim.actions import YAW_SIGN, world_directions
from uavdqn.sim.airframe import GRAVITY, PLANT
from uavdqn.sim.config import FlightConfig


def set_point_velocity(actions: np.ndarray, yaw: np.ndarray, cfg: FlightConfig) -> np.ndarray:
    """Commanded world-frame velocity (N, 3) of each action at each heading."""
    v = world_directions(actions, yaw)
    v[:, :2] *= cfg.speed
    v[:, 2] *= cfg.climb_speed
    return v


def propose_motion(position: np.ndarray, velocity: np.ndarray, wind: np.ndarray,
                   yaw: np.ndarray, actions: np.ndarray, cfg: FlightConfig,
                   rngs: Sequence[np.random.Generator] | None) -> tuple[np.ndarray, np.ndarray]:
    """Target position (N, 3) and new yaw (N,) for one step; updates ``velocity`` and
    ``wind`` in place for inertial dynamics.

    Args:
        rngs: one generator per UAV, needed when ``cfg.stochastic``; UAV i draws only from
            ``rngs[i]`` so a batch reproduces N single simulations.
    """
    dt = cfg.control_period
    new_yaw = yaw + YAW_SIGN[actions] * cfg.yaw_step
    new_yaw = (new_yaw + math.pi) % (2 * math.pi) - math.pi
    v_cmd = set_point_velocity(actions, yaw, cfg)
    if cfg.dynamics == "kinematic":
        return position + v_cmd * dt, new_yaw
    accel = (v_cmd - velocity) / cfg.time_constant
    norm = np.linalg.norm(accel, axis=1, keepdims=True)
    accel *= np.minimum(1.0, cfg.max_accel / np.maximum(norm, 1e-12))
    v_new = velocity + accel * dt
    displacement = 0.5 * (velocity + v_new) * dt
    velocity[:] = v_new
    if cfg.stochastic:
        if rngs is None or len(rngs) != len(position):
            raise ValueError("stochastic dynamics need one random generator per UAV")
        noise = np.stack([r.standard_normal(6) for r in rngs])
        if cfg.wind_gust_std > 0:
            a = dt / cfg.wind_gust_tau
            wind[:] = wind * (1 - a) + cfg.wind_gust_std * math.sqrt(2 * a) * noise[:, :3]
            displacement += wind * dt
        if cfg.position_noise_std > 0:
            displacement += cfg.position_noise_std * noise[:, 3:]
    return position + displacement, new_yaw


#: The airframe fields that ``randomize_airframe`` scales, each by its own factor.
RANDOMIZED_FIELDS = ("mass", "ixx", "iyy", "izz", "max_thrust", "max_torque", "motor_tau",
                     "drag", "drag_vertical")


def draw_conditions(cfg: FlightConfig, rng: np.random.Generator | None
                    ) -> tuple[np.ndarray, np.ndarray, float]:
    """One episode's quadrotor, steady wind (3,) and gust strength (m/s).

    Without randomisation (or without ``rng``) these are the configured airframe and wind,
    and nothing is drawn; with it, the draws come from ``rng`` only (the slot's generator), in
    a fixed order: the airframe's factors, then the wind's speed, direction and gust strength.
    """
    row = cfg.airframe.row()
    wind = np.array(cfg.steady_wind)
    gust = cfg.wind_gust_std
    if rng is None:
        return row, wind, gust
    if cfg.randomize_airframe > 0:
        spread = cfg.randomize_airframe
        factors = rng.uniform(1.0 - spread, 1.0 + spread, len(RANDOMIZED_FIELDS))
        for name, factor in zip(RANDOMIZED_FIELDS, factors):
            row[PLANT[name]] *= factor
        # a randomised airframe must still lift itself with room to manoeuvre
        weight = row[PLANT["mass"]] * GRAVITY
        row[PLANT["max_thrust"]] = max(row[PLANT["max_thrust"]], 0.4 * weight)
    if cfg.randomize_wind:
        speed = rng.uniform(0.0, cfg.wind_speed)
        angle = rng.uniform(0.0, 2 * math.pi)
        wind = np.array([speed * math.cos(angle), speed * math.sin(angle), 0.0])
        gust = float(rng.uniform(0.0, cfg.wind_gust_std))
    return row, wind, gust
