"""How far the collision guard's linear model misses the quadrotor's flight, per period.

Before each 0.5 s period the guard predicts the flight of the set-point it chooses with the
velocity loop's linear model (``uavdqn.sim.prevention.predicted_paths``). This flies 16 UAVs of
``RandomCity-v0`` on the quadrotor with the guard on (a random policy that mostly flies
forward), records each period's chosen set-point, and prints the mean and the RMS of (where
the UAV is at the period's end) minus (where the model said it would be), per world axis. A
steady wind blows along +y (``--wind`` m/s, direction 90 degrees) on top of gusts of 2 m/s.

Usage: python scripts/guard_model_error.py [--wind 4.0] [--steps 300]
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import uavdqn  # noqa: F401  (registers the envs)
import uavdqn.sim.core as core
import uavdqn.sim.prevention as prevention
from uavdqn.runtime import configure_threads


def main() -> None:
    """Fly, record the guard's predictions, print the errors."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--wind", type=float, default=4.0, help="steady wind (m/s) along +y")
    parser.add_argument("--steps", type=int, default=300)
    args = parser.parse_args()
    configure_threads(1)
    chosen: dict[str, tuple] = {}
    limit = prevention.limit_set_points

    def recording(scene, position, velocity, v_cmd, scene_of, cfg):
        out = limit(scene, position, velocity, v_cmd, scene_of, cfg)
        chosen["last"] = (position.copy(), velocity.copy(), out.copy(),
                          prevention.loop_gains(cfg), cfg.control_period)
        return out

    core.limit_set_points = recording
    env = gym.make_vec("uavdqn/RandomCity-v0", num_envs=16, dynamics="quadrotor",
                       wind_gust_std=2.0, wind_speed=args.wind, wind_direction_deg=90.0,
                       collision_prevention=1.5, max_steps=100)
    sim = env.unwrapped._task.sim
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    errors = []
    for _ in range(args.steps):
        env.step(np.where(rng.uniform(size=16) < 0.6, 1, rng.integers(0, 9, size=16)))
        if "last" in chosen:
            position, velocity, set_point, gains, period = chosen.pop("last")
            if len(position) == 16:  # every UAV flew this period
                predicted = prevention.predicted_paths(position, velocity, set_point, gains,
                                                       period)[:, 4]
                errors.append(sim.position - predicted)
    core.limit_set_points = limit
    e = np.concatenate(errors)
    e = e[np.linalg.norm(e, axis=1) < 5.0]  # a UAV reset this period flew no prediction
    print(f"steady wind {args.wind:g} m/s along +y, gusts 2 m/s: {len(e)} periods; "
          f"error at the period's end (x, y, z): mean {np.round(e.mean(0), 3).tolist()} m, "
          f"RMS {np.round(np.sqrt((e ** 2).mean(0)), 3).tolist()} m")


if __name__ == "__main__":
    main()
