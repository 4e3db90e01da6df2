"""Collision prevention: the flight controller holds the quadrotor off what it can measure.

A real flight stack does this below the pilot: PX4's collision prevention (parameter
``CP_DIST``) limits the velocity set-point towards obstacles, in position and velocity modes,
so that the vehicle can always stop a kept distance short of them. Here the obstacle sensor is
ideal and all-round (as a 3D 360-degree lidar with range finders up and down would be: the
city's exact geometry, the ground, the ceiling and the map's edge). The pilot's action and what it
sees are unchanged; only the set-point the controller flies is limited.

PX4 limits the set-point at the controller's rate; our pilot commands a new set-point once per
0.5 s period, and the UAV still carries its momentum from the last one (a sidestep out of
forward flight keeps drifting forward). So the limit looks ahead along the whole predicted
flight. Before each period it predicts, for each of a few set-points (the command at full,
half, quarter and zero speed, a full-speed brake against the UAV's motion, and a full-speed
retreat from the nearest obstacle), the path of the period and of a full stop after it, and
measures the smallest clearance along each path. The period and the first period of the stop
are flown through the flight model itself (:func:`uavdqn.sim.quadrotor.fly_quadrotors`: the
nominal airframe, from the UAV's whole state: attitude, rotor speeds and integrator too) in
the wind the UAV measures now (:func:`measured_wind`: a drag-fusion estimate, as PX4's EKF2
makes from the accelerometer), held constant; the rest of the stop with the velocity loop's
linear model (a P loop of gain k per axis: a velocity error decays as exp(-k t)).

It flies the fastest share of the command whose path keeps ``collision_prevention`` metres
clear of everything; when none does (a gust or the UAV's drift has brought it closer), the
set-point that keeps the most clearance, the command's shares first among those within
:data:`PROBE_STEP` of the best: the UAV may move, but not come closer than it already is, and
it backs away from what it drifts towards. When every path touches something (a gust has left
no set-point that stops clear), the one that touches latest: the most time before contact,
for the next period's prediction to find a way out.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from uavdqn.sim.config import FlightConfig
from uavdqn.sim.quadrotor import fly_quadrotors
from uavdqn.world.sweep import path_clearance

#: Resolution (m) of the clearance probe along each predicted path: the sphere march's floor.
PROBE_STEP = 0.05
#: The fractions of the commanded speed tried, fastest first.
SCALES = (1.0, 0.5, 0.25, 0.0)
#: Sample times of the predicted path inside the period, as fractions of it (the period of
#: hover after it is sampled at its middle and end).
PERIOD_SAMPLES = np.array([0.25, 0.5, 0.75, 1.0])
#: Sample times of the linear model's stop (after the period of hover flown through the
#: kernel), in units of 1/k (98% stopped at 4).
STOP_SAMPLES = np.array([0.5, 1.0, 2.0, 4.0])
#: Offset (m) of the central differences that find the direction away from obstacles.
GRADIENT_STEP = 0.1


def stop_paths(position: np.ndarray, velocity: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """Positions (N, 4, 3) of UAVs at ``position`` moving at ``velocity`` that are told to
    hover, at the four :data:`STOP_SAMPLES`, under a P velocity loop of per-axis ``gains``
    (3,)."""
    k = gains[None, None, :]
    decay = (1.0 - np.exp(-STOP_SAMPLES))[None, :, None]
    return position[:, None, :] + velocity[:, None, :] * decay / k


def loop_gains(cfg: FlightConfig) -> np.ndarray:
    """The velocity loop's P gains per world axis (x, y, z), as the linear model uses them."""
    ctrl = cfg.controller
    return np.array([ctrl.vel_p_xy, ctrl.vel_p_xy, ctrl.vel_p_z])


def measured_wind(velocity: np.ndarray, wind: np.ndarray, drag_ratio: np.ndarray) -> np.ndarray:
    """The horizontal wind (N, 3; z = 0) a drag-fusion estimator measures: the accelerometer
    feels the rotor drag of the airspeed, ``drag (v - w)``, and the estimator divides it by the
    nominal airframe's drag (PX4's EKF2 does this with ``EKF2_MCOEF``). Exact on the nominal
    airframe; off by the airspeed times ``drag_ratio - 1`` (N,: the UAV's drag over the
    nominal one) on another one.

    Args:
        velocity: the UAVs' world velocity (N, 3).
        wind: the wind blowing at them (N, 3).
        drag_ratio: (N,) each UAV's rotor drag coefficient over the nominal airframe's.
    """
    estimate = velocity - drag_ratio[:, None] * (velocity - wind)
    estimate[:, 2] = 0.0
    return estimate


def predicted_paths(state: Sequence[np.ndarray], set_points: np.ndarray,
                    yaw_rate: np.ndarray, wind: np.ndarray, nominal: np.ndarray,
                    gains: np.ndarray, cfg: FlightConfig) -> np.ndarray:
    """Positions (M, 11, 3) of the flights of ``set_points`` (M, 3), M a multiple of the N
    UAVs of ``state`` (try j flies UAV ``j % N``): the start, four samples of the period and
    two of a period of hover after it, both flown through the flight model, then four of the
    rest of the stop (module docstring).

    Args:
        state: the UAVs' quadrotor state, the arrays of
            :func:`~uavdqn.sim.quadrotor.fly_quadrotors` (position, velocity, attitude, rates,
            rotor speeds, integrator, yaw set-point), one row per UAV; not modified.
        yaw_rate: (N,) the commanded yaw rates (rad/s) of the period, for every try.
        wind: (N, 3) the wind the guard measures (:func:`measured_wind`), held through both
            periods.
        nominal, gains: the airframe and controller rows the controller flies with.
    """
    m, count = len(set_points) // len(state[0]), len(set_points)
    copies = [np.tile(a, (m,) + (1,) * (a.ndim - 1)) for a in state]
    wind, plant = np.tile(wind, (m, 1)), np.tile(nominal, (count, 1))
    sub = cfg.substeps
    path = np.empty((count, sub + 1, 3))
    at = np.rint(np.concatenate([[0.0], PERIOD_SAMPLES]) * sub).astype(int)
    parts = []
    for flown, rate, samples in ((set_points, np.tile(yaw_rate, m), at),
                                 (np.zeros((count, 3)), np.zeros(count), at[2::2])):
        fly_quadrotors(*copies, np.ascontiguousarray(flown), rate, wind, wind, plant, nominal,
                       gains, 1.0 / cfg.physics_hz, sub, path)
        parts.append(path[:, samples])
    parts.append(stop_paths(copies[0], copies[1], loop_gains(cfg)))
    return np.concatenate(parts, axis=1)


def limit_set_points(scene, state: Sequence[np.ndarray], v_cmd: np.ndarray,
                     yaw_rate: np.ndarray, wind: np.ndarray, scene_of: np.ndarray,
                     nominal: np.ndarray, gains: np.ndarray, cfg: FlightConfig) -> np.ndarray:
    """The velocity set-points (N, 3) that ``cfg.collision_prevention`` lets the controller fly.

    Args:
        scene: the UAVs' :class:`~uavdqn.world.scene.SceneBatch`.
        state: the UAVs' quadrotor state (:func:`predicted_paths`); not modified.
        v_cmd: the commanded world velocities (N, 3).
        yaw_rate: the commanded yaw rates (N,).
        wind: the wind the guard measures (N, 3; :func:`measured_wind`).
        scene_of: (N,) each UAV's scene.
        nominal, gains: the airframe and controller rows the controller flies with.

    Returns:
        A new (N, 3) array: per UAV the chosen set-point (module docstring).
    """
    n = len(v_cmd)
    keep = cfg.collision_prevention
    position, velocity = state[0], state[1]
    speed = np.linalg.norm(velocity, axis=1, keepdims=True)
    brake = np.where(speed > 1e-9, -velocity / np.maximum(speed, 1e-9) * cfg.speed, 0.0)
    tries = np.concatenate([v_cmd * s for s in SCALES]
                           + [brake, away_from_obstacles(scene, position, scene_of, cfg)])
    m = len(tries) // n
    paths = predicted_paths(state, tries, yaw_rate, wind, nominal, gains, cfg)
    clear, contact = path_clearance(scene, paths, cfg.radius, keep, np.tile(scene_of, m),
                                    PROBE_STEP)
    clear, contact = clear.reshape(m, n), contact.reshape(m, n)
    best = clear.max(axis=0)
    enough = np.where(best >= keep - 1e-9, keep - 1e-9, best - PROBE_STEP)
    choice = np.argmax(clear >= enough[None, :], axis=0)
    latest = np.argmax(contact >= contact.max(axis=0)[None, :], axis=0)
    choice = np.where(best < 0.0, latest, choice)  # every path touches: the latest contact
    return tries.reshape(m, n, 3)[choice, np.arange(n)]


def away_from_obstacles(scene, position: np.ndarray, scene_of: np.ndarray,
                        cfg: FlightConfig) -> np.ndarray:
    """Full-speed set-points (N, 3) up the clearance's gradient at each UAV (zero where no
    obstacle is within ``collision_prevention``)."""
    n = len(position)
    offsets = np.concatenate([np.eye(3), -np.eye(3)]) * GRADIENT_STEP
    probes = (position[:, None, :] + offsets[None, :, :]).reshape(-1, 1, 3)
    clear = path_clearance(scene, np.concatenate([probes, probes], axis=1), cfg.radius,
                           cfg.collision_prevention, np.repeat(scene_of, 6),
                           PROBE_STEP)[0].reshape(n, 6)
    grad = clear[:, :3] - clear[:, 3:]
    norm = np.linalg.norm(grad, axis=1, keepdims=True)
    scale = np.array([cfg.speed, cfg.speed, cfg.climb_speed])
    return np.where(norm > 1e-9, grad / np.maximum(norm, 1e-9), 0.0) * scale
