"""One training run on one thread against the same run on two: what the second core buys.

The shipped recipes train one seed per core (``threads=1``, two seeds side by side on the
reference machine). A user with one seed to train asks whether ``threads=2`` (Numba's renderer
and PyTorch's convolutions on both cores) makes that seed faster. This trains the same short
run (``--config``, ``--steps`` steps of which a quarter are random actions before learning
starts, no evaluation, no selection) with ``threads=1`` and ``threads=2``, and with
``threads=2`` under ``OMP_WAIT_POLICY=PASSIVE`` (PyTorch's OpenMP threads sleep at once after
a parallel region instead of spinning, so they do not hold the core that Numba's threads
want), each in a fresh interpreter, alternating. Printed: the training loop's wall time of
each (the run's ``summary.json``), medians, the median per-round ratio against one thread, and
whether the variants' episode logs are the same as one thread's.

Usage: python benchmarks/train_threads.py [--config quadrotor-city] [--steps 16000] [--rounds 2]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

VARIANTS = {"threads=1": ("1", {}), "threads=2": ("2", {}),
            "threads=2, OMP passive": ("2", {"OMP_WAIT_POLICY": "PASSIVE"})}


def train_once(config: str, steps: int, threads: str, env: dict[str, str], out: Path
               ) -> tuple[float, list[dict[str, str]]]:
    """The wall time (s) of one short training and its episode rows without the clock."""
    cmd = [sys.executable, "-m", "uavdqn.cli", "train", "--config", config, "--out", str(out),
           "--no-progress", "seed=5", f"threads={threads}", f"total_steps={steps}",
           f"learning_starts={steps // 4}", "eval_interval=100000000", "eval_episodes=2",
           "select_top=0", "checkpoint_interval=100000000"]
    subprocess.run(cmd, check=True, env={**os.environ, **env}, stdout=subprocess.DEVNULL)
    wall = float(json.loads((out / "summary.json").read_text())["wall_time_s"])
    rows = [{k: v for k, v in r.items() if k != "wall_time"}
            for r in csv.DictReader((out / "episodes.csv").open())]
    return wall, rows


def main() -> None:
    """Alternate the variants for ``--rounds`` rounds and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="quadrotor-city")
    parser.add_argument("--steps", type=int, default=16000)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    walls: dict[str, list[float]] = {name: [] for name in VARIANTS}
    same: dict[str, bool] = {name: True for name in VARIANTS}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            reference = None
            for name, (threads, env) in VARIANTS.items():
                out = Path(tmp) / f"{r}-{threads}-{len(env)}"
                wall, rows = train_once(args.config, args.steps, threads, env, out)
                walls[name].append(wall)
                reference = rows if reference is None else reference
                same[name] &= rows == reference
                print(f"round {r + 1}: {name:24s} {wall:7.1f} s", flush=True)
    base = walls["threads=1"]
    print(f"\n{args.config}, {args.steps} steps, median of {args.rounds} (s); ratio = "
          "one thread's time / the variant's, per round")
    for name, times in walls.items():
        ratio = statistics.median(b / t for b, t in zip(base, times))
        print(f"{name:24s} {statistics.median(times):7.1f} s  {ratio:4.2f}x  "
              f"episodes {'the same' if same[name] else 'differ'}")


if __name__ == "__main__":
    main()
