"""One run on two cores: ``env_process=true`` against the sequential loop, in one run.

With ``env_process`` the trainer steps the envs (rendering, collisions, the planner's
cost-to-go for every new city) in a child process while it takes the gradient steps owed for
the previous env step (:mod:`uavdqn.envs.worker`). Both settings train
the same config for the same steps with ``threads=1``, each in a fresh ``uavdqn train``
process, alternating which goes first; the figure is the training loop's wall time
(``summary.json``'s ``wall_time_s``: collecting and learning, no selection). Medians and the
median of the per-pair ratios are printed: the machine is shared and noisy, and the ratio only
means something when nothing else runs on it. Usage:

    python benchmarks/env_process.py [--config random-city] [--steps 20000] [--pairs 2]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path


def timed_run(config: str, steps: int, worker: bool, folder: Path) -> float:
    """Train in a fresh process and return its training loop's wall time (s)."""
    out = folder / f"env_process-{worker}"
    subprocess.run([sys.executable, "-m", "uavdqn.cli", "train", "--config", config,
                    "--out", str(out), f"total_steps={steps}", f"learning_starts={steps // 6}",
                    "eval_interval=0", "select_top=0", "threads=1", f"env_process={worker}",
                    "--no-progress"], check=True, stdout=subprocess.DEVNULL)
    wall = json.loads((out / "summary.json").read_text())["wall_time_s"]
    return float(wall)


def main() -> None:
    """Print each pair's wall times, then the medians and the median speed-up."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="random-city")
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--pairs", type=int, default=2)
    args = ap.parse_args()
    seq, par, ratios = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.pairs):
            order = (False, True) if k % 2 == 0 else (True, False)
            times = {o: timed_run(args.config, args.steps, o, Path(tmp) / str(k)) for o in order}
            seq.append(times[False])
            par.append(times[True])
            ratios.append(times[False] / times[True])
            print(f"pair {k}: sequential {times[False]:.1f} s, env_process {times[True]:.1f} s, "
                  f"speed-up {ratios[-1]:.2f}x", flush=True)
    print(f"{args.config}, {args.steps:,} steps: sequential {statistics.median(seq):.1f} s, "
          f"env_process {statistics.median(par):.1f} s; median speed-up "
          f"{statistics.median(ratios):.2f}x ({min(ratios):.2f}-{max(ratios):.2f}x)")


if __name__ == "__main__":
    main()
