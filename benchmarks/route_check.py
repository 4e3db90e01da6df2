"""Drawing random routes: the reachability check by components against the A* search.

``place_route`` draws a start and a destination and keeps them when the planner can connect
them. It used to run A* for every draw (``shortest_path(...).reachable``); it now looks the
two voxels up in the free voxels' components (``route_reachable``), labelled once per layout
and shared by every route drawn in it. Both are timed here on the same draws, and the routes
drawn are checked to be the same:

- fixed cities with ``route="random"`` (``paper``, ``helsinki``): one labelling, then every
  route is a lookup;
- ``RandomCity-v0``'s case, a new layout for every route (``generate_city``): the first draw
  of a layout is still checked by A* (labelling costs about one search), and only a layout
  that needs a second draw is labelled.

Usage: python benchmarks/route_check.py [--routes 20] [--cities 20]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from uavdqn.envs.config import EnvConfig
from uavdqn.envs.task import CityTask
from uavdqn.world import generator, planner


def _a_star(city, radius: float, resolution: float, label: bool = True) -> bool:
    return planner.shortest_path(city, radius, resolution).reachable


def fixed_city(name: str, routes: int, check) -> tuple[float, float, list]:
    """(seconds of the first route, median seconds of the others, the routes) in a fresh copy
    of the preset city (so no labelling is inherited)."""
    generator.route_reachable = check
    task = CityTask(1, EnvConfig.from_kwargs(city=name, route="random"))
    rng = np.random.default_rng(7)
    took, drawn = [], []
    for _ in range(routes):
        start = time.perf_counter()
        routed = generator.place_route(task.base_city, task._route_spec, rng, many=True)
        took.append(time.perf_counter() - start)
        drawn.append((routed.start, routed.destination))
    return took[0], statistics.median(took[1:]), drawn


def new_layouts(difficulty: str, cities: int, check) -> tuple[float, list]:
    """(median seconds per generated city, the cities) with ``check`` as the route check."""
    generator.route_reachable = check
    rng = np.random.default_rng(3)
    took, drawn = [], []
    for _ in range(cities):
        start = time.perf_counter()
        city = generator.generate_city(difficulty, seed=rng)
        took.append(time.perf_counter() - start)
        drawn.append(city.to_dict())
    return statistics.median(took), drawn


def main() -> None:
    """Print both checks' times per workload and their ratio; stop if the draws differ."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--routes", type=int, default=20)
    parser.add_argument("--cities", type=int, default=20)
    args = parser.parse_args()
    components = planner.route_reachable
    new_layouts("medium", 2, components)  # compile the kernels
    planner.free_components(np.zeros((2, 2, 2), bool))
    print(f"{'workload':<30} {'A* (ms)':>10} {'components (ms)':>16} {'speed-up':>9}")
    for name in ("paper", "helsinki"):
        a_first, a_rest, a_routes = fixed_city(name, args.routes, _a_star)
        c_first, c_rest, c_routes = fixed_city(name, args.routes, components)
        if a_routes != c_routes:
            raise SystemExit(f"{name}: the two checks drew different routes")
        print(f"{name + ', a route':<30} {a_rest * 1e3:10.1f} {c_rest * 1e3:16.1f} "
              f"{a_rest / c_rest:8.1f}x   (the first: {a_first * 1e3:.0f} / "
              f"{c_first * 1e3:.0f} ms, labelling included)")
    for difficulty in ("medium", "mixed", "hard"):
        a, a_cities = new_layouts(difficulty, args.cities, _a_star)
        c, c_cities = new_layouts(difficulty, args.cities, components)
        if a_cities != c_cities:
            raise SystemExit(f"{difficulty}: the two checks drew different cities")
        print(f"{difficulty + ', a new city':<30} {a * 1e3:10.1f} {c * 1e3:16.1f} {a / c:8.2f}x")
    generator.route_reachable = components


if __name__ == "__main__":
    main()
