"""The SB3 PPO baseline of the benchmark's reference table: Stable-Baselines3's PPO, out of
the box, trained on the same env and options as ``configs/random-city.yaml`` (the unseen-city
pilot's camera, goal vector and reward), then put on ``uavdqn bench`` like any user's model.

PPO gets no frame stack: SB3's ``VecFrameStack`` would stack the goal vector too, and the goal
vector already carries the UAV's last actions and its trail. Its hyperparameters are SB3's
Atari-style ones (rl-zoo), with the config's discount; nothing here was tuned.

Usage (the reference row in docs/results.md gives the budget it was trained with):

    python scripts/train_sb3_ppo.py --steps 200000 --out runs/sb3-ppo.zip
    uavdqn bench runs/sb3-ppo.zip --frame-stack 1 $(python scripts/train_sb3_ppo.py --sets)
"""

from __future__ import annotations

import argparse
import time

import uavdqn
from uavdqn.dqn.config import TrainConfig
from uavdqn.dqn.pilot import sensor_env_kwargs


def bench_sets(config: TrainConfig) -> list[str]:
    """The ``--set KEY=VALUE`` arguments that give ``uavdqn bench`` the config's sensors."""
    out = []
    for key, value in sensor_env_kwargs(config).items():
        text = f"[{','.join(str(v) for v in value)}]" if isinstance(value, (list, tuple)) \
            else str(value).lower() if isinstance(value, bool) else str(value)
        out += ["--set", f"{key}={text}"]
    return out


def main() -> None:
    """Train, save, print the bench command."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200_000, help="env steps of training")
    parser.add_argument("--envs", type=int, default=16, help="UAVs collecting at once")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--config", default="random-city", help="whose env options to use")
    parser.add_argument("--out", default="runs/sb3-ppo.zip", help="the model file")
    parser.add_argument("--sets", action="store_true",
                        help="only print the bench's --set arguments for the config")
    args = parser.parse_args()
    config = TrainConfig.load(args.config)
    if args.sets:
        print(" ".join(bench_sets(config)))
        return
    from stable_baselines3 import PPO

    uavdqn.configure_threads()
    env = uavdqn.make_sb3_vec_env(config.env_id, args.envs, **config.env_kwargs)
    env.seed(args.seed)
    model = PPO("MultiInputPolicy", env, n_steps=128, batch_size=256, n_epochs=4,
                learning_rate=2.5e-4, clip_range=0.1, ent_coef=0.01, vf_coef=0.5,
                gamma=config.gamma, seed=args.seed, device="cpu", verbose=0)
    started = time.perf_counter()
    model.learn(args.steps)
    model.save(args.out)
    minutes = (time.perf_counter() - started) / 60
    print(f"PPO: {args.steps:,} steps in {minutes:.1f} min, saved {args.out}")
    print("judge it: uavdqn bench " + args.out + " --frame-stack 1 " +
          " ".join(bench_sets(config)))


if __name__ == "__main__":
    main()
