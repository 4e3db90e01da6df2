"""How far the collision guard's prediction misses the quadrotor's flight, per period.

Before each 0.5 s period the guard predicts the flight of each set-point it considers
(``uavdqn.sim.prevention.predicted_paths``: the flight model from the UAV's state, in the wind
it measures now). This flies 16 UAVs of ``RandomCity-v0`` on the quadrotor with the guard
on (a random policy that mostly flies forward), records each period's chosen set-point, and
prints the mean and the RMS of (where the UAV is at the period's end) minus (where the
prediction said it would be), per world axis, and the same for the velocity loop's linear
model alone (a velocity error decaying as exp(-k t): the guard's prediction before 0.3). A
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

    def recording(scene, state, v_cmd, yaw_rate, wind, scene_of, nominal, gains, cfg):
        out = limit(scene, state, v_cmd, yaw_rate, wind, scene_of, nominal, gains, cfg)
        chosen["last"] = ([a.copy() for a in state], out.copy(), yaw_rate.copy(), wind.copy(),
                          nominal, gains, cfg)
        return out

    core.limit_set_points = recording
    env = gym.make_vec("uavdqn/RandomCity-v0", num_envs=16, dynamics="quadrotor",
                       wind_gust_std=2.0, wind_speed=args.wind, wind_direction_deg=90.0,
                       collision_prevention=1.5, max_steps=100)
    sim = env.unwrapped._task.sim
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    errors: dict[str, list] = {"the guard's prediction": [], "the linear model": []}
    for _ in range(args.steps):
        env.step(np.where(rng.uniform(size=16) < 0.6, 1, rng.integers(0, 9, size=16)))
        if "last" in chosen:
            state, set_point, yaw_rate, wind, nominal, gains, cfg = chosen.pop("last")
            if len(set_point) == 16:  # every UAV flew this period
                predicted = prevention.predicted_paths(state, set_point, yaw_rate, wind,
                                                       nominal, gains, cfg)[:, 4]
                k, t = prevention.loop_gains(cfg), cfg.control_period
                linear = state[0] + set_point * t + (state[1] - set_point) * (
                    1.0 - np.exp(-k * t)) / k
                errors["the guard's prediction"].append(sim.position - predicted)
                errors["the linear model"].append(sim.position - linear)
    core.limit_set_points = limit
    kept = np.linalg.norm(np.concatenate(errors["the linear model"]), axis=1) < 5.0
    print(f"steady wind {args.wind:g} m/s along +y, gusts 2 m/s: {kept.sum()} periods; "
          "error at the period's end (x, y, z):")
    for name, values in errors.items():
        e = np.concatenate(values)[kept]  # a UAV reset this period flew no prediction
        print(f"  {name}: mean {np.round(e.mean(0), 3).tolist()} m, "
              f"RMS {np.round(np.sqrt((e ** 2).mean(0)), 3).tolist()} m, "
              f"95th percentile of the miss {np.percentile(np.linalg.norm(e, axis=1), 95):.2f} m")


if __name__ == "__main__":
    main()
