"""The cost-to-go field: expanded on demand (what the envs use) against a baseline revision.

Every random-city episode with ``progress: path`` (and the autopilot) reads a cost-to-go
field: the grid's Dijkstra distance to the destination. ``cost_to_go`` expands it on demand,
as A* from the destination aimed at the route's start, only as far as the lookups need; until
round Y every episode computed the whole field (by buckets). Per city, on this tree and on the
code of ``--baseline REV`` (a git revision checked out into a temporary worktree), each in a
fresh interpreter, alternating, this times:

- the field's first lookup, at the start (what a reset costs, where the route check does not
  build the field: a new city's route check now expands it this far itself);
- the lookups of a whole flight: the planner's path, densely, each point jittered by up to
  ``--wander`` metres (a pilot that strays), with the fraction of the grid expanded;

and checks that both trees look up the same costs, bit for bit. Figures are medians over
cities and repeats; the ratios are taken per city. Usage:

    python benchmarks/planner.py --baseline REV [--cities 8] [--repeats 2] [--wander 20]
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from env_speed import ROOT, baseline_src, run_child

_CHILD = r"""
import hashlib, itertools, json, sys, time
import numpy as np
from uavdqn.world import generate_city, shortest_path
from uavdqn.world.generator import DIFFICULTIES
from uavdqn.world.planner import cost_to_go
name, cities, wander = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
cost_to_go(generate_city("easy", seed=0))(np.zeros(3))  # compiled kernels loaded
rows = []
for seed in range(cities):
    city = generate_city(DIFFICULTIES[name], seed=seed)
    pts = shortest_path(city).waypoints
    dense = np.concatenate([np.linspace(a, b, max(2, int(np.linalg.norm(b - a) / 2.0)))
                            for a, b in itertools.pairwise(pts)])
    points = dense + np.random.default_rng(seed).uniform(-wander, wander, dense.shape)
    city = generate_city(DIFFICULTIES[name], seed=seed)
    city = city.with_route(city.start, city.destination)  # no field yet (the route check
    # of a new city may have built one), the grid already built, as in both trees' resets
    t = time.perf_counter()
    field = cost_to_go(city)
    field(np.asarray(city.start.position))
    t_start = time.perf_counter() - t
    looked = field(points)
    t_flight = time.perf_counter() - t
    rows.append({"start": t_start, "flight": t_flight,
                 "expanded": float(getattr(field, "expanded", 1.0)),
                 "hash": hashlib.sha256(looked.tobytes()).hexdigest()})
print(json.dumps(rows))
"""


def measure(src: Path, name: str, cities: int, wander: float) -> list[dict]:
    """Per-city timings of one style on the package in ``src``, in a fresh interpreter."""
    return run_child(src, _CHILD, name, cities, wander, NUMBA_NUM_THREADS="1")


def main() -> None:
    """Print, per style, both trees' median times at the start and over a flight."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", required=True, help="a git revision to compare against")
    ap.add_argument("--cities", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--wander", type=float, default=20.0)
    ap.add_argument("--difficulties", nargs="+", default=["medium", "hard", "walls", "forest"])
    args = ap.parse_args()
    with baseline_src(args.baseline) as base_src:
        trees = {"this": ROOT / "src", "base": base_src}
        runs: dict[tuple[str, str], list[list[dict]]] = {}
        for r in range(args.repeats):
            for name in args.difficulties:
                order = list(trees.items()) if r % 2 == 0 else list(trees.items())[::-1]
                for tree, src in order:
                    runs.setdefault((tree, name), []).append(
                        measure(src, name, args.cities, args.wander))
    print(f"wander {args.wander:g} m, one thread; ms, median over {args.cities} cities x "
          f"{args.repeats} repeats; ratio = baseline / this tree, per city")
    print(f"{'style':<8} {'start: base':>11} {'this':>6} {'ratio':>6}   {'flight: base':>12} "
          f"{'this':>6} {'ratio':>6} {'expanded':>8}")
    for name in args.difficulties:
        this = [c for run in runs[("this", name)] for c in run]
        base = [c for run in runs[("base", name)] for c in run]
        if any(a["hash"] != b["hash"] for a, b in zip(this, base)):
            raise SystemExit(f"{name}: the two trees looked up different costs")
        med = {k: (statistics.median(c[k] for c in base) * 1e3,
                   statistics.median(c[k] for c in this) * 1e3) for k in ("start", "flight")}
        ratio = {k: statistics.median(b[k] / a[k] for a, b in zip(this, base))
                 for k in ("start", "flight")}
        expanded = statistics.median(c["expanded"] for c in this)
        print(f"{name:<8} {med['start'][0]:11.1f} {med['start'][1]:6.1f} {ratio['start']:5.1f}x"
              f"   {med['flight'][0]:12.1f} {med['flight'][1]:6.1f} {ratio['flight']:5.1f}x"
              f" {expanded:8.1%}")


if __name__ == "__main__":
    main()
