"""Env throughput where users run it: steps/s of the native vector env, against a baseline.

The workload of the throughput issue: 64 UAVs with the shipped unseen-city sensor options
(``configs/random-city.yaml``'s ``env_kwargs``), flown by a random policy that mostly flies
forward (70% ``forward``, else uniform), so episodes are about 20 steps long, as early in any
training, and resets (a new city, its route and its cost-to-go field) weigh as they do then.

Measured in the same run, each in a fresh interpreter, alternating:

- ``RandomCity-v0`` at each ``--difficulty`` (a new city every episode), ``PaperCity-v0``
  (one fixed city, the renderer's speed with the same options) and ``PaperCity-v0`` with
  ``route="random"`` (a new start and destination in the fixed city every episode);
- the same on the code of ``--baseline REF`` (a git revision, checked out into a temporary
  worktree), so that a speed-up is a ratio against the code it replaces on the same machine;
- with ``--city-workers N``, ``RandomCity-v0`` and the random routes again on each tree with
  ``city_workers=N`` (the next cities or routes built in N worker processes), each against the
  baseline's same setting;
- the ratio of ``RandomCity-v0`` (its faster setting) to the fixed city, on this tree.

The machine is shared and noisy: medians over ``--repeats`` and the median of the per-pair
ratios are printed. Usage:

    python benchmarks/env_speed.py [--baseline HEAD~3] [--repeats 3] [--city-workers 1]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent

_CHILD = r"""
import json, sys, time
import gymnasium as gym, numpy as np, yaml
import uavdqn
from uavdqn.runtime import configure_threads
env_id, difficulty, steps, threads, config, workers = sys.argv[1:7]
configure_threads(int(threads))
kw = dict(yaml.safe_load(open(config))["env_kwargs"])
kw.pop("difficulty", None)
kw["goal_vector"] = True
if int(workers):
    kw["city_workers"] = int(workers)
if env_id.endswith("RandomCity-v0"):
    kw["difficulty"] = difficulty
elif difficulty == "random-routes":
    kw["route"] = "random"
env = gym.make_vec(env_id, num_envs=64, **kw)
rng = np.random.default_rng(0)
env.reset(seed=0)
def fly(n):
    for _ in range(n):
        env.step(np.where(rng.uniform(size=64) < 0.7, 1, rng.integers(0, 9, size=64)))
fly(max(10, int(steps) // 5))  # warm-up: compiled kernels, the first cities
t = time.perf_counter()
fly(int(steps))
print(json.dumps({"steps_per_s": 64 * int(steps) / (time.perf_counter() - t)}))
env.close()
"""


@contextlib.contextmanager
def baseline_src(rev: str) -> Iterator[Path]:
    """The ``src`` folder of git revision ``rev``, checked out into a temporary worktree that
    is removed afterwards (the baseline other benchmarks compare against, too)."""
    with tempfile.TemporaryDirectory() as tmp:
        wt = Path(tmp) / "baseline"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(wt), rev],
                       check=True, capture_output=True)
        try:
            yield wt / "src"
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(wt)],
                           check=False, capture_output=True)


def run_child(src: Path, code: str, *args: object, **env: str) -> Any:
    """The JSON that ``code`` prints last, run with ``args`` in a fresh interpreter on the
    package in ``src`` (the other benchmarks' children run through this too)."""
    out = subprocess.run([sys.executable, "-c", code, *map(str, args)],
                         env={**os.environ, "PYTHONPATH": str(src), **env}, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def measure(src: Path, env_id: str, difficulty: str, steps: int, threads: int,
            workers: int = 0) -> float:
    """Steps/s of one workload on the package in ``src``, in a fresh interpreter."""
    return float(run_child(src, _CHILD, env_id, difficulty, steps, threads,
                           ROOT / "configs" / "random-city.yaml", workers)["steps_per_s"])


def main() -> None:
    """Time every workload on this tree (and on the baseline), alternating; print medians."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", help="a git revision to compare against")
    parser.add_argument("--difficulty", default="medium,mixed,hard")
    parser.add_argument("--steps", type=int, default=300, help="vector steps timed per run")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--city-workers", type=int, default=0,
                        help="also time the random cities and routes with this many city workers")
    args = parser.parse_args()
    trees = {"this tree": ROOT / "src"}
    with contextlib.ExitStack() as stack:
        if args.baseline:
            trees[f"baseline {args.baseline}"] = stack.enter_context(baseline_src(args.baseline))
        difficulties = args.difficulty.split(",")
        workloads = [("uavdqn/PaperCity-v0", "-"), ("uavdqn/PaperCity-v0", "random-routes")] \
            + [("uavdqn/RandomCity-v0", d) for d in difficulties]
        times: dict[tuple, list[float]] = {}
        for r in range(args.repeats):
            order = list(trees.items()) if r % 2 == 0 else list(trees.items())[::-1]
            for env_id, diff in workloads:
                counts = [0]
                if args.city_workers and diff != "-":  # random cities or random routes
                    counts.append(args.city_workers)
                for name, src in order:
                    for workers in counts if r % 2 == 0 else counts[::-1]:
                        rate = measure(src, env_id, diff, args.steps, args.threads, workers)
                        times.setdefault((name, workers, env_id, diff), []).append(rate)
    print(f"64 UAVs, mostly-forward random policy, threads={args.threads}, "
          f"median of {args.repeats} (steps/s)")
    base = f"baseline {args.baseline}" if args.baseline else None
    median = statistics.median
    for env_id, diff in workloads:
        label = env_id.split("/")[1] + ("" if diff == "-" else f" {diff}")
        for workers in (0, args.city_workers) if args.city_workers else (0,):
            if ("this tree", workers, env_id, diff) not in times:
                continue
            row = [f"{label:28s}", f"{f'+{workers} workers' if workers else '':11s}"]
            for name in trees:
                row.append(f"{name}: {median(times[(name, workers, env_id, diff)]):6.0f}")
            if base:
                ratios = [a / b for a, b in zip(times[("this tree", workers, env_id, diff)],
                                                times[(base, workers, env_id, diff)])]
                row.append(f"({median(ratios):.2f}x)")
            print("  ".join(row))
    fixed = median(times[("this tree", 0, "uavdqn/PaperCity-v0", "-")])
    for diff in difficulties:
        best = max(median(times[("this tree", w, "uavdqn/RandomCity-v0", diff)])
                   for w in {0, args.city_workers})
        print(f"this tree, RandomCity-v0 {diff} (the faster setting) / PaperCity-v0 fixed: "
              f"{best / fixed:.2f}")
    if base:
        print(f"ratios: this tree against {base}, the same setting in the same repeat, median")


if __name__ == "__main__":
    main()
