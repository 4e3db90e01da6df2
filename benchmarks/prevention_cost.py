"""What collision prevention costs: steps/s with it on and off, in the simulator and in the env.

A random policy that mostly flies forward (70% ``forward``), so the guard often has something
to limit, in gusts of 2 m/s on the nominal airframe:

- **simulator**: ``FlightSim.step`` alone for ``--envs`` UAVs in one generated ``medium`` city,
  a collided UAV put back where it started (untimed): the guard's own cost;
- **env**: ``configs/quadrotor-city.yaml``'s env (camera, new city per episode): what a
  training sees, where the guard also saves the resets of the collisions it prevents.

Each measurement runs in this process, alternating off and on, ``--repeats`` times; the medians
and the median of the per-pair ratios are printed (the machine is shared and noisy). Usage:

    python benchmarks/prevention_cost.py [--distance 1.5] [--steps 300] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import yaml

import uavdqn  # noqa: F401  (registers the envs)
from uavdqn.runtime import configure_threads
from uavdqn.sim import FlightConfig, FlightSim
from uavdqn.world import SceneBatch, generate_city

CONFIG = Path(__file__).resolve().parent.parent / "configs" / "quadrotor-city.yaml"
JUDGED = {"randomize_wind": False, "randomize_airframe": 0.0, "wind_speed": 0.0,
          "wind_gust_std": 2.0}


def sim_steps_per_second(distance: float, steps: int, num_uavs: int) -> float:
    """UAV steps per second of ``FlightSim.step`` alone over ``steps`` batched steps (the
    resets of collided UAVs are not timed)."""
    city = generate_city("medium", seed=0)
    sim = FlightSim(num_uavs, SceneBatch.from_city(city),
                    FlightConfig(dynamics="quadrotor", wind_gust_std=2.0,
                                 collision_prevention=distance))
    rng = np.random.default_rng(0)
    starts = np.tile(city.start.position, (num_uavs, 1))
    yaws = rng.uniform(-np.pi, np.pi, num_uavs)
    sim.reset(range(num_uavs), starts, yaws)
    rngs = [np.random.default_rng(i) for i in range(num_uavs)]
    elapsed = 0.0
    for _ in range(steps):
        actions = np.where(rng.random(num_uavs) < 0.7, 1, rng.integers(0, 9, num_uavs))
        t = time.perf_counter()
        out = sim.step(actions, rngs)
        elapsed += time.perf_counter() - t
        done = np.flatnonzero(out.terminated)
        if len(done):
            sim.reset(done, starts[done], yaws[done])
    return steps * num_uavs / elapsed


def env_steps_per_second(distance: float, steps: int, num_envs: int) -> float:
    """UAV steps per second of the env over ``steps`` vector steps (after a warm-up of 20)."""
    cfg = yaml.safe_load(CONFIG.read_text())
    kwargs = {**cfg["env_kwargs"], **cfg.get("eval_env_kwargs", {}), **JUDGED,
              "collision_prevention": distance}
    env = gym.make_vec(cfg["env_id"], num_envs=num_envs, **kwargs)
    rng = np.random.default_rng(0)
    env.reset(seed=0)

    def act() -> np.ndarray:
        return np.where(rng.random(num_envs) < 0.7, 1, rng.integers(0, 9, num_envs))

    for _ in range(20):
        env.step(act())
    t = time.perf_counter()
    for _ in range(steps):
        env.step(act())
    elapsed = time.perf_counter() - t
    env.close()
    return steps * num_envs / elapsed


def main() -> None:
    """Print the table of medians and the ratio."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--distance", type=float, default=1.5)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--envs", type=int, default=16)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    configure_threads(args.threads)
    sim_steps_per_second(args.distance, 5, args.envs)  # compile outside the timing
    print("| measured | off (steps/s) | on | on / off |\n| --- | --- | --- | --- |")
    for name, measure in (("simulator", sim_steps_per_second), ("env", env_steps_per_second)):
        off, on = [], []
        for _ in range(args.repeats):
            off.append(measure(0.0, args.steps, args.envs))
            on.append(measure(args.distance, args.steps, args.envs))
        ratio = statistics.median(b / a for a, b in zip(off, on))
        print(f"| {name} | {statistics.median(off):,.0f} | {statistics.median(on):,.0f} | "
              f"{ratio:.2f}x |")
    print(f"collision_prevention={args.distance:g}, {args.envs} UAVs, medians of "
          f"{args.repeats} alternating runs")


if __name__ == "__main__":
    main()
