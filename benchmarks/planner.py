"""The cost-to-go's Dijkstra: buckets (what the envs use) against the binary heap.

Every random-city episode with ``progress: path`` (and the autopilot) computes one cost-to-go
field: Dijkstra from the destination over the whole occupancy grid. ``dijkstra_field`` expands
it bucket by bucket; ``grid_search(..., target=-1)`` is the heap version it replaced, kept
for A* and as the reference. Both run on the same grids in this run, alternating, and every
field is checked to be equal bit for bit. Figures are medians over cities and repeats; the
ratio is taken per city. Usage:

    python benchmarks/planner.py [--cities 8] [--repeats 3] [--difficulties medium hard walls]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from uavdqn.world import OccupancyGrid, SceneBatch, generate_city
from uavdqn.world.generator import DIFFICULTIES
from uavdqn.world.planner import _OFFSETS, _connect, dijkstra_field, grid_search


def _time(fn, args: tuple, repeats: int) -> tuple[float, np.ndarray]:
    """Median seconds of ``fn(*args)`` over ``repeats`` calls, and its cost field."""
    took, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn(*args)
        took.append(time.perf_counter() - t)
    if isinstance(out, tuple):
        out = out[0]
    return statistics.median(took), out


def main() -> None:
    """Print, per difficulty, the grid size, each version's median time and their ratio."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cities", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--difficulties", nargs="+", default=["medium", "hard", "walls", "forest"])
    args = ap.parse_args()
    warm = np.zeros((2, 2, 2), bool)
    grid_search(warm, 1.0, np.zeros(1, np.int64), np.zeros(1), -1, _OFFSETS)
    dijkstra_field(warm, 1.0, np.zeros(1, np.int64), np.zeros(1), _OFFSETS)
    print(f"{'difficulty':<11} {'grid':>14} {'heap ms':>8} {'buckets ms':>10} {'speed-up':>8}")
    for name in args.difficulties:
        heap_ms, bucket_ms, ratios = [], [], []
        for seed in range(args.cities):
            city = generate_city(DIFFICULTIES[name], seed=seed)
            grid = OccupancyGrid.from_city(city, 2.0, 0.5)
            goal = np.asarray(city.destination.position, dtype=np.float64)
            src, cost = _connect(grid, SceneBatch.from_city(city), goal, 0.5)
            a, heap = _time(grid_search, (grid.blocked, 2.0, src, cost, -1, _OFFSETS),
                            args.repeats)
            b, buckets = _time(dijkstra_field, (grid.blocked, 2.0, src, cost, _OFFSETS),
                               args.repeats)
            if not np.array_equal(heap, buckets):
                raise SystemExit(f"{name} seed {seed}: the two fields differ")
            heap_ms.append(a * 1e3)
            bucket_ms.append(b * 1e3)
            ratios.append(a / b)
        shape = "x".join(str(n) for n in grid.shape)
        print(f"{name:<11} {shape:>14} {statistics.median(heap_ms):8.1f} "
              f"{statistics.median(bucket_ms):10.1f} {statistics.median(ratios):7.2f}x")


if __name__ == "__main__":
    main()
