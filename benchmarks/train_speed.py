"""Training speed: uavdqn's DQN trainer against Stable-Baselines3's DQN, in one run.

Both train on the same environment with the same network (Nature CNN, a 512-unit layer, a linear
Q head: uavdqn with ``dueling=false``), batch size, train frequency, gradient steps, learning
start and number of parallel UAVs; only the machinery differs: uavdqn steps its native batched
vector env and its frame-deduplicating replay memory, SB3 steps a ``DummyVecEnv`` of single envs
with ``VecFrameStack`` and its own ``ReplayBuffer``. Printed: env steps/s, gradient updates/s,
the ratio, and replay memory bytes per transition of both. Each side runs in a fresh
interpreter, so that neither inherits the other's thread or floating-point settings.

Timed on both sides: the training loop (collecting and learning), that is SB3's ``learn()`` and
uavdqn's ``TrainResult.wall_time``; building the envs, networks, optimiser and memory is not
(it is a constant, not a rate). uavdqn's figure also includes its final one-episode evaluation
and checkpoint, which SB3 does not do: that bias is against uavdqn. With ``--repeats`` the two
alternate, each run in its own interpreter, and the medians and the median of the per-pair
ratios are printed: this machine is shared and noisy. ``--size`` sets both sides' frame size
(84, the env's default and the Nature DQN's; the shipped configs train on 42).

Usage: python benchmarks/train_speed.py [--env uavdqn/PaperCity-v0] [--size 84] [--steps 6000]
       [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import statistics
import tempfile
import time
from pathlib import Path

import gymnasium as gym

import uavdqn
from uavdqn.dqn.config import TrainConfig
from uavdqn.dqn.replay import ReplayMemory
from uavdqn.dqn.trainer import train


def run_uavdqn(env_id: str, steps: int, args) -> tuple[float, float, float]:
    """(env steps/s, updates/s) of the training loop, and replay bytes per transition."""
    cfg = TrainConfig(env_id=env_id, env_kwargs=_env_kwargs(args), num_envs=args.envs,
                      total_steps=steps,
                      learning_starts=args.learning_starts, buffer_size=args.buffer,
                      batch_size=args.batch, train_frequency=args.train_freq, dueling=False,
                      double_dqn=False, n_step=1, eval_interval=0, eval_episodes=1,
                      eval_envs=1, checkpoint_interval=10 * steps, seed=0)
    with tempfile.TemporaryDirectory() as tmp:
        # the loop's wall-clock (see the module docstring)
        loop = train(cfg, tmp, progress=False).wall_time
        updates = _updates(Path(tmp))
    memory = ReplayMemory(args.buffer, args.envs, (args.size, args.size), 4)
    return steps / loop, updates / loop, memory.nbytes / memory.capacity


def _updates(run: Path) -> int:
    """Gradient updates recorded in the run's last checkpoint."""
    ckpt = run / "checkpoints" / (run / "checkpoints" / "latest").read_text().strip()
    return int(json.loads((ckpt / "state.json").read_text())["updates"])


def run_sb3(env_id: str, steps: int, args) -> tuple[float, float, float]:
    """The same measurement for Stable-Baselines3's DQN."""
    from stable_baselines3 import DQN
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecFrameStack

    venv = VecFrameStack(make_vec_env(env_id, n_envs=args.envs, seed=0,
                                      env_kwargs=_env_kwargs(args)), n_stack=4)
    # SB3 counts train_freq in vector steps (n_envs transitions each): to learn once per
    # train_freq transitions like uavdqn, train every vector step with n_envs / train_freq
    # gradient steps.
    per_step = max(1, round(args.envs / args.train_freq))
    model = DQN("CnnPolicy", venv, buffer_size=args.buffer, learning_starts=args.learning_starts,
                batch_size=args.batch, train_freq=1, gradient_steps=per_step,
                target_update_interval=2000, verbose=0, seed=0, device="cpu")
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps)
    total = time.perf_counter() - t0
    rb = model.replay_buffer
    nbytes = rb.observations.nbytes + rb.actions.nbytes + rb.rewards.nbytes + rb.dones.nbytes
    if getattr(rb, "next_observations", None) is not None:
        nbytes += rb.next_observations.nbytes
    per = nbytes / (rb.buffer_size * rb.n_envs)
    return steps / total, model._n_updates / total, per


def _env_kwargs(args) -> dict:
    """Env options of both sides: the frame size."""
    return {"width": args.size, "height": args.size}


def main() -> None:
    """Print the comparison."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="uavdqn/PaperCity-v0")
    parser.add_argument("--steps", type=int, default=6000)
    parser.add_argument("--envs", type=int, default=8)
    parser.add_argument("--size", type=int, default=84,
                        help="frame width and height (84: the env's default and the Nature "
                             "DQN's; 42: the shipped configs')")
    parser.add_argument("--learning-starts", type=int, default=1000)
    parser.add_argument("--buffer", type=int, default=20_000)
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--train-freq", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=1,
                        help="runs of each side, alternating (medians are printed)")
    args = parser.parse_args()
    threads = uavdqn.configure_threads()
    gym.make(args.env, **_env_kwargs(args)).reset(seed=0)  # load the kernels before timing
    print(f"{args.env}: {args.size}x{args.size} frames, {args.steps:,} env steps, "
          f"{args.envs} envs, batch {args.batch}, "
          f"1 update per {args.train_freq} env steps after {args.learning_starts:,}; "
          f"{threads} threads")
    # each in a fresh interpreter: uavdqn sets torch's threads explicitly and flushes denormals,
    # process-wide state that changes SB3's speed too (an explicit torch.set_num_threads made
    # SB3 about 30% slower here), so SB3 runs as its users run it
    runs: dict[str, list[tuple[float, float, float]]] = {"uavdqn": [], "stable-baselines3": []}
    for _ in range(args.repeats):
        for name, fn in (("stable-baselines3", run_sb3), ("uavdqn", run_uavdqn)):
            with multiprocessing.get_context("spawn").Pool(1, maxtasksperchild=1) as pool:
                runs[name].append(pool.apply(fn, (args.env, args.steps, args)))
    ratios = [(o[0] / t[0], o[1] / t[1]) for o, t in zip(runs["uavdqn"],
                                                         runs["stable-baselines3"])]
    print(f"{'':>22} {'env steps/s':>12} {'updates/s':>10} {'replay bytes/transition':>24}")
    for name, rows in runs.items():
        print(f"{name:>22} {_median(rows, 0):>12.0f} {_median(rows, 1):>10.1f} "
              f"{_median(rows, 2):>24,.0f}")
    memory_ratio = _median(runs["stable-baselines3"], 2) / _median(runs["uavdqn"], 2)
    print(f"{'ratio':>22} {_median(ratios, 0):>11.2f}x {_median(ratios, 1):>9.2f}x "
          f"{memory_ratio:>23.1f}x less")
    if args.repeats > 1:
        print(f"medians of {args.repeats} runs each; per-pair env-step ratios: "
              + ", ".join(f"{r[0]:.2f}x" for r in ratios))


def _median(rows: list[tuple[float, ...]], column: int) -> float:
    return statistics.median(row[column] for row in rows)


if __name__ == "__main__":
    main()
