"""One run on two cores: ``env_process=true`` against the sequential loop, in one run.

With ``env_process`` the trainer steps the envs (rendering, collisions, the planner's
cost-to-go for every new city) in a child process while it takes the gradient steps owed for
the previous env step (:mod:`uavdqn.envs.worker`). Both settings train
the same config for the same steps with ``threads=1``, each in a fresh ``uavdqn train``
process, alternating which goes first; the figure is the training loop's wall time
(``summary.json``'s ``wall_time_s``: collecting and learning, no selection). Medians and the
median of the per-pair ratios are printed: the machine is shared and noisy, and the ratio only
means something when nothing else runs on it.

A new run's first steps are not a trained agent's: its short episodes draw a new city (a
generation, an A* check and a Dijkstra field) every few dozen steps, so the envs weigh more
than they do late in a run. ``--from RUN`` times that late phase: each side resumes a copy of
RUN's latest checkpoint (``--resume``: the trained networks fly, and the replay memory, which
checkpoints do not hold, refills for the first fifth of the steps) and trains ``--steps``
more. Usage:

    python benchmarks/env_process.py [--config random-city] [--steps 20000] [--pairs 2]
    python benchmarks/env_process.py --from runs/rc-s0 --steps 40000 --pairs 2
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path


def _train(out: Path, worker: bool, *args: str) -> float:
    """``uavdqn train --out out ARGS`` in a fresh process, with the settings both sides share;
    returns the run's ``wall_time_s`` (its training loop, all sessions)."""
    subprocess.run([sys.executable, "-m", "uavdqn.cli", "train", "--out", str(out), *args,
                    "eval_interval=0", "select_top=0", "threads=1", f"env_process={worker}",
                    "--no-progress"], check=True, stdout=subprocess.DEVNULL)
    return float(json.loads((out / "summary.json").read_text())["wall_time_s"])


def timed_run(config: str, steps: int, worker: bool, folder: Path) -> float:
    """Train in a fresh process and return its training loop's wall time (s)."""
    return _train(folder / f"env_process-{worker}", worker, "--config", config,
                  f"total_steps={steps}", f"learning_starts={steps // 6}")


def timed_resume(run: Path, steps: int, worker: bool, folder: Path) -> float:
    """Resume a copy of ``run``'s latest checkpoint for ``steps`` more steps in a fresh process
    and return the resumed session's training loop wall time (s)."""
    out = folder / f"env_process-{worker}"
    latest = (run / "checkpoints" / "latest").read_text().strip()
    (out / "checkpoints").mkdir(parents=True)
    for name in ("config.yaml", "summary.json", "episodes.csv", "evals.csv"):
        shutil.copy(run / name, out / name)
    shutil.copytree(run / "checkpoints" / latest, out / "checkpoints" / latest)
    (out / "checkpoints" / "latest").write_text(latest)
    state = json.loads((out / "checkpoints" / latest / "state.json").read_text())
    wall0 = float(state["wall_time"])  # the training seconds the resumed run starts from
    return _train(out, worker, "--resume", f"total_steps={int(state['global_step']) + steps}",
                  f"learning_starts={steps // 5}") - wall0


def main() -> None:
    """Print each pair's wall times, then the medians and the median speed-up."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="random-city")
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--pairs", type=int, default=2)
    ap.add_argument("--from", dest="run", type=Path, default=None,
                    help="resume this trained run's latest checkpoint instead of a new run")
    args = ap.parse_args()
    if args.run is not None and not (args.run / "checkpoints" / "latest").is_file():
        ap.error(f"{args.run} holds no checkpoint to resume: pass a run folder of uavdqn train")
    label = args.config if args.run is None else f"{args.run} resumed"
    seq, par, ratios = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.pairs):
            order = (False, True) if k % 2 == 0 else (True, False)
            folder = Path(tmp) / str(k)
            times = {o: timed_run(args.config, args.steps, o, folder) if args.run is None
                     else timed_resume(args.run, args.steps, o, folder) for o in order}
            seq.append(times[False])
            par.append(times[True])
            ratios.append(times[False] / times[True])
            print(f"pair {k}: sequential {times[False]:.1f} s, env_process {times[True]:.1f} s, "
                  f"speed-up {ratios[-1]:.2f}x", flush=True)
    print(f"{label}, {args.steps:,} steps: sequential {statistics.median(seq):.1f} s, "
          f"env_process {statistics.median(par):.1f} s; median speed-up "
          f"{statistics.median(ratios):.2f}x ({min(ratios):.2f}-{max(ratios):.2f}x)")


if __name__ == "__main__":
    main()
