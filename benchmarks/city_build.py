"""What one new city costs, against a baseline: built, sent and received as ``city_workers`` do.

A reset of ``RandomCity-v0`` with the shipped unseen-city options (``progress: path``) builds a
city, its route and the start of its cost-to-go field (:func:`uavdqn.envs.prefetch.build`);
with ``city_workers`` a worker does that and pickles the city as ``envs/prefetch.py`` does
(packed, on trees that pack it), and the env's process unpickles it. This times the three
per city, at each ``--difficulty``, on this tree and on ``--baseline REV`` (a git revision in
a temporary worktree), each in a fresh interpreter on one thread, alternating, and prints
medians and the median ratio of each pair. The received cities are
held 64 at a time, as a 64-UAV env holds them; ``worker`` is a worker's part (built and
pickled). The cities as they arrive are hashed on both trees (layout, route, primitives,
occupancy grid, and the field's costs along the route, whatever its search had expanded): a
speed-up must not change a single value.

    python benchmarks/city_build.py --baseline HEAD~1 [--cities 150] [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from env_speed import ROOT, baseline_src, run_child

_CHILD = r"""
import hashlib, json, pickle, sys, time
import numpy as np
from uavdqn.envs.prefetch import build
try:  # as a worker pickles a new city (packed, on trees that pack it)
    from uavdqn.envs.prefetch import _dumps, _loads
    dumps, loads = (lambda c: _dumps(c, None)), (lambda d: _loads(d, None))
except ImportError:
    dumps, loads = (lambda c: pickle.dumps(c, protocol=pickle.HIGHEST_PROTOCOL)), pickle.loads
from uavdqn.runtime import configure_threads
from uavdqn.world.geometry import city_primitives
from uavdqn.world.occupancy import OccupancyGrid
from uavdqn.world.planner import cost_to_go
configure_threads(1)
difficulty, n = sys.argv[1], int(sys.argv[2])
builder = ("city", difficulty, 0.5, True)
rng = np.random.default_rng(12345)
for _ in range(10):  # compiled kernels, warm caches
    loads(dumps(build(builder, rng)))
h = hashlib.sha256()
held, t_build, t_dumps, t_loads = [], 0.0, 0.0, 0.0
for _ in range(n):  # as a worker builds and sends a city, and the env's process takes it
    t0 = time.perf_counter()
    city = build(builder, rng)
    t1 = time.perf_counter()
    data = dumps(city)
    t2 = time.perf_counter()
    held.append(loads(data))
    t3 = time.perf_counter()
    t_build, t_dumps, t_loads = t_build + t1 - t0, t_dumps + t2 - t1, t_loads + t3 - t2
    city = held[-1]  # the city as it arrived
    if len(held) > 64:
        held.pop(0)
    h.update(json.dumps(city.to_dict(), sort_keys=True).encode())
    h.update(b"".join(a.tobytes() for a in city_primitives(city)))
    h.update(OccupancyGrid.from_city(city, 2.0, 0.5).blocked.tobytes())
    probes = np.linspace(city.start.position, city.destination.position, 16)
    h.update(cost_to_go(city, 0.5)(probes).tobytes())  # costs, whatever was expanded before
    del city, data
print(json.dumps({"build": t_build / n * 1e3, "dumps": t_dumps / n * 1e3,
                  "loads": t_loads / n * 1e3, "hash": h.hexdigest()}))
"""

PARTS = ("build", "dumps", "loads")


def measure(src: Path, difficulty: str, cities: int) -> dict:
    """Milliseconds per city of each part, and the cities' hash, on the package in ``src``."""
    return run_child(src, _CHILD, difficulty, cities)


def main() -> None:
    """Time the parts on this tree and the baseline, alternating; print medians and ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True, help="a git revision to compare against")
    parser.add_argument("--difficulty", default="medium,mixed,hard")
    parser.add_argument("--cities", type=int, default=150)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    with baseline_src(args.baseline) as base:
        trees = {"this tree": ROOT / "src", f"baseline {args.baseline}": base}
        for difficulty in args.difficulty.split(","):
            runs: dict[str, list[dict]] = {name: [] for name in trees}
            for r in range(args.repeats):
                for name, src in list(trees.items())[:: 1 if r % 2 == 0 else -1]:
                    runs[name].append(measure(src, difficulty, args.cities))
            new, old = runs.values()
            rows = [(part, statistics.median(w[part] for w in new),
                     statistics.median(o[part] for o in old),
                     statistics.median(o[part] / w[part] for o, w in zip(old, new)))
                    for part in PARTS]
            worker = [(w["build"] + w["dumps"], o["build"] + o["dumps"]) for w, o in zip(new, old)]
            rows.append(("worker", statistics.median(w for w, _ in worker),
                         statistics.median(o for _, o in worker),
                         statistics.median(o / w for w, o in worker)))
            for part, this, that, ratio in rows:
                print(f"{difficulty:7s} {part:6s}  this tree {this:6.2f} ms  baseline "
                      f"{that:6.2f} ms  {ratio:.2f}x faster (median of {args.repeats} pairs)")
            same = {run["hash"] for run in new} == {run["hash"] for run in old}
            print(f"{difficulty:7s} cities {'identical' if same else 'DIFFERENT'} on both trees")


if __name__ == "__main__":
    main()
