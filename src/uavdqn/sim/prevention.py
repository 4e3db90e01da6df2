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
retreat from the nearest obstacle), the path of the period and of a full stop after it, with
the velocity loop's own linear model (a P loop of gain k per axis: a velocity error decays as
exp(-k t)), and measures the smallest clearance along each path. It flies the fastest share of
the command whose path keeps ``collision_prevention`` metres clear of everything; when none
does (a gust or the UAV's drift has brought it closer), the set-point that keeps the most
clearance, the command's shares first among those within :data:`PROBE_STEP` of the best: the
UAV may move, but not come closer than it already is, and it backs away from what it drifts
towards.
"""

from __future__ import annotations

import numpy as np

from uavdqn.sim.config import FlightConfig
from uavdqn.world.sweep import path_clearance

#: Resolution (m) of the clearance probe along each predicted path: the sphere march's floor.
PROBE_STEP = 0.05
#: The fractions of the commanded speed tried, fastest first.
SCALES = (1.0, 0.5, 0.25, 0.0)
#: Sample times of the predicted path inside the period, as fractions of it.
PERIOD_SAMPLES = np.array([0.25, 0.5, 0.75, 1.0])
#: Sample times of the predicted stop after the period, in units of 1/k (98% stopped at 4).
STOP_SAMPLES = np.array([0.5, 1.0, 2.0, 4.0])
#: Offset (m) of the central differences that find the direction away from obstacles.
GRADIENT_STEP = 0.1


def predicted_paths(position: np.ndarray, velocity: np.ndarray, set_point: np.ndarray,
                    gains: np.ndarray, period: float) -> np.ndarray:
    """Positions (N, 9, 3) of UAVs at ``position`` moving at ``velocity`` that fly
    ``set_point`` for one ``period`` and then hover: the start, four samples of the period and
    four of the stop, under a P velocity loop of per-axis ``gains`` (3,)."""
    k = gains[None, None, :]
    t = (PERIOD_SAMPLES * period)[None, :, None]
    v0, vs = velocity[:, None, :], set_point[:, None, :]
    during = position[:, None, :] + vs * t + (v0 - vs) * (1.0 - np.exp(-k * t)) / k
    at_end = set_point + (velocity - set_point) * np.exp(-gains * period)
    stop = during[:, -1:, :] + at_end[:, None, :] * (1.0 - np.exp(-STOP_SAMPLES))[None, :, None] / k
    return np.concatenate([position[:, None, :], during, stop], axis=1)


def loop_gains(cfg: FlightConfig) -> np.ndarray:
    """The velocity loop's P gains per world axis (x, y, z), as the linear model uses them."""
    ctrl = cfg.controller
    return np.array([ctrl.vel_p_xy, ctrl.vel_p_xy, ctrl.vel_p_z])


def limit_set_points(scene, position: np.ndarray, velocity: np.ndarray, v_cmd: np.ndarray,
                     scene_of: np.ndarray, cfg: FlightConfig) -> np.ndarray:
    """The velocity set-points (N, 3) that ``cfg.collision_prevention`` lets the controller fly.

    Args:
        scene: the UAVs' :class:`~uavdqn.world.scene.SceneBatch`.
        position, velocity: each UAV's position and world velocity (N, 3).
        v_cmd: the commanded world velocities (N, 3).
        scene_of: (N,) each UAV's scene.

    Returns:
        A new (N, 3) array: per UAV the chosen set-point (module docstring).
    """
    n = len(v_cmd)
    keep = cfg.collision_prevention
    speed = np.linalg.norm(velocity, axis=1, keepdims=True)
    brake = np.where(speed > 1e-9, -velocity / np.maximum(speed, 1e-9) * cfg.speed, 0.0)
    tries = np.concatenate([v_cmd * s for s in SCALES]
                           + [brake, away_from_obstacles(scene, position, scene_of, cfg)])
    m = len(tries) // n
    paths = predicted_paths(np.tile(position, (m, 1)), np.tile(velocity, (m, 1)), tries,
                            loop_gains(cfg), cfg.control_period)
    clear = path_clearance(scene, paths, cfg.radius, keep, np.tile(scene_of, m),
                           PROBE_STEP).reshape(m, n)
    best = clear.max(axis=0)
    enough = np.where(best >= keep - 1e-9, keep - 1e-9, best - PROBE_STEP)
    choice = np.argmax(clear >= enough[None, :], axis=0)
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
                           PROBE_STEP).reshape(n, 6)
    grad = clear[:, :3] - clear[:, 3:]
    norm = np.linalg.norm(grad, axis=1, keepdims=True)
    scale = np.array([cfg.speed, cfg.speed, cfg.climb_speed])
    return np.where(norm > 1e-9, grad / np.maximum(norm, 1e-9), 0.0) * scale
