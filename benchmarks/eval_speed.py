"""A training run's evaluations, against a baseline: seconds per evaluation of a shipped pilot.

``uavdqn train`` evaluates its agent every ``eval_interval`` steps on the same episodes (the
same seed each time), and a selection flies every candidate on one set of episodes. This flies
``--pilot`` (a shipped agent) as a training run of its config would: ``eval_episodes``
episodes on ``eval_envs`` sub-envs, its judged options, the training evaluations' seed,
``--evals`` times in a row after a warm-up on another seed (compiled kernels, loaded weights).
The first timed evaluation is a run's first; the later ones are what each further evaluation
costs. Each tree runs in a fresh interpreter (this one and ``--baseline REV``, a git revision
in a temporary worktree), alternating; medians and the median ratio of the pairs are printed,
and the evaluations' results are compared: a speed-up must not change a figure. Usage:

    python benchmarks/eval_speed.py --baseline HEAD~1 [--pilot pretrained:paper] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from env_speed import ROOT, baseline_src, run_child

_CHILD = r"""
import hashlib, json, sys, time
from uavdqn.dqn.loading import greedy_policy, judged_env_kwargs, load_agent
from uavdqn.evaluation.metrics import evaluate
from uavdqn.evaluation.seeds import TRAINING_EVAL_SEED
from uavdqn.runtime import configure_threads
pilot, evals, threads = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
configure_threads(threads)
agent, cfg, _ = load_agent(pilot)
def run(seed):
    return evaluate(greedy_policy(agent), cfg.env_id, cfg.eval_episodes, cfg.eval_envs,
                    seed=seed, frame_stack=cfg.frame_stack, env_kwargs=judged_env_kwargs(cfg))
run(TRAINING_EVAL_SEED + 999)  # warm-up on other episodes
times, results = [], []
for _ in range(evals):
    t = time.perf_counter()
    results.append(json.dumps(run(TRAINING_EVAL_SEED + cfg.seed).to_dict(), sort_keys=True))
    times.append(time.perf_counter() - t)
print(json.dumps({"first": times[0], "later": times[1:],
                  "hash": hashlib.sha1("".join(results).encode()).hexdigest()}))
"""


def measure(src: Path, pilot: str, evals: int, threads: int) -> dict:
    """Seconds of each timed evaluation, and the results' hash, on the package in ``src``."""
    return run_child(src, _CHILD, pilot, evals, threads)


def main() -> None:
    """Time the evaluations on this tree and the baseline, alternating; print medians, ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True, help="a git revision to compare against")
    parser.add_argument("--pilot", default="pretrained:paper", help="a shipped agent or a run")
    parser.add_argument("--evals", type=int, default=4, help="timed evaluations per process")
    parser.add_argument("--threads", type=int, default=2, help="as `uavdqn train`'s default")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    if args.evals < 2:
        parser.error("--evals must be at least 2: the first and a later evaluation")
    with baseline_src(args.baseline) as base:
        trees = {"this tree": ROOT / "src", f"baseline {args.baseline}": base}
        runs: dict[str, list[dict]] = {name: [] for name in trees}
        for r in range(args.repeats):
            for name, src in list(trees.items())[:: 1 if r % 2 == 0 else -1]:
                runs[name].append(measure(src, args.pilot, args.evals, args.threads))
    new, old = runs.values()
    for part, of in (("first", lambda run: run["first"]),
                     ("later", lambda run: statistics.median(run["later"]))):
        ratio = statistics.median(of(o) / of(w) for o, w in zip(old, new))
        print(f"{part} evaluation  this tree {statistics.median(map(of, new)):.2f} s  baseline "
              f"{statistics.median(map(of, old)):.2f} s  {ratio:.2f}x faster (median of "
              f"{args.repeats} pairs)")
    same = {run["hash"] for run in new} == {run["hash"] for run in old}
    print(f"results {'identical' if same else 'DIFFERENT'} on both trees")


if __name__ == "__main__":
    main()
