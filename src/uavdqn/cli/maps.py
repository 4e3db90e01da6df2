"""``uavdqn map generate|import-osm|show`` and ``uavdqn demo``: cities and the autopilot."""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from uavdqn.cli.common import city_arg


def cmd_map_generate(args: argparse.Namespace) -> int:
    """``uavdqn map generate``: write a city file."""
    from uavdqn.world import DIFFICULTIES, FIXED_CITIES, generate_city, load_preset, shortest_path

    if args.preset in FIXED_CITIES:
        city = load_preset(args.preset)
    else:
        city = generate_city(DIFFICULTIES[args.preset], seed=args.seed,
                             name=args.name or f"{args.preset}-{args.seed}")
    out = city.save(args.out)
    path = shortest_path(city)
    print(f"{city.name}: {len(city.buildings)} buildings, {len(city.trees)} trees, size "
          f"{city.size[0]:g} x {city.size[1]:g} m, ceiling {city.ceiling:g} m")
    print(f"route: straight line {city.start_to_destination:.1f} m, shortest path "
          f"{path.length:.1f} m")
    print(f"wrote {out}")
    return 0


def _xyz(text: str) -> tuple[float, float, float]:
    """``x,y,z`` in metres, for argparse."""
    try:
        x, y, z = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} must be three numbers x,y,z in "
                                         "metres") from None
    if not all(math.isfinite(v) for v in (x, y, z)):
        raise argparse.ArgumentTypeError(f"{text!r} must be finite numbers")
    return x, y, z


def cmd_map_import_osm(args: argparse.Namespace) -> int:
    """``uavdqn map import-osm``: a city file from an OpenStreetMap extract."""
    from uavdqn.world import shortest_path
    from uavdqn.world.osm import import_osm, parse_bbox

    bbox = parse_bbox(args.bbox) if args.bbox else None
    if (args.start is None) != (args.destination is None):
        raise ValueError("give --start and --destination together (or neither, to have them "
                         "chosen)")
    if not args.out.endswith(".json") or Path(args.out).is_dir():
        raise ValueError(f"--out {args.out}: give a .json file path for the city")
    from uavdqn.world.osm import MAX_HEIGHT as MAX_HEIGHT_M
    from uavdqn.world.osm import MAX_SIZE

    if args.size is not None and args.size > MAX_SIZE:
        raise ValueError(f"--size {args.size:g}: at most {MAX_SIZE:g} m (the planner's grid of "
                         "a larger square does not fit in memory); give a smaller --size")
    if args.start is not None and args.destination is not None and math.dist(
            args.start, args.destination) <= 3.0:
        raise ValueError("--start and --destination are within the destination's 3 m radius "
                         "of each other: the flight would be over before it began; move one")
    city, counts = import_osm(args.file, bbox=bbox, size=args.size, seed=args.seed,
                              name=args.name, start=args.start, destination=args.destination)
    path = shortest_path(city)
    if not path.reachable:
        raise ValueError("the planner cannot reach the destination from the start; move them")
    out = city.save(args.out)
    capped = f", {counts['capped_heights']} heights capped at {MAX_HEIGHT_M:g} m" \
        if counts["capped_heights"] else ""
    print(f"{city.name}: {counts['buildings']} buildings ({counts['osm_buildings']} in OSM, "
          f"{counts['dropped_buildings']} parts dropped{capped}), {len(city.trees)} trees "
          f"({counts['trees']} of {counts['tree_nodes']} tree nodes, {counts['park_trees']} "
          f"in parks and woods), size {city.size[0]:g} x {city.size[1]:g} m, ceiling "
          f"{city.ceiling:g} m")
    print(f"route: straight line {city.start_to_destination:.1f} m, shortest path "
          f"{path.length:.1f} m")
    print(f"wrote {out} ({city.attribution})")
    return 0


def cmd_map_show(args: argparse.Namespace) -> int:
    """``uavdqn map show``: draw a city from above."""
    from uavdqn.viz import plot_city, save_figure
    from uavdqn.world import shortest_path

    city = city_arg(args.city, args.seed)
    path = None if args.no_path else shortest_path(city).waypoints
    out = save_figure(plot_city(city, path), args.out)
    print(f"wrote {out}")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """``uavdqn demo``: the autopilot flies the task; a map and camera frames are saved."""
    import gymnasium as gym

    import uavdqn  # noqa: F401  (registers the envs)
    from uavdqn.sim.actions import ACTION_NAMES
    from uavdqn.sim.autopilot import Autopilot
    from uavdqn.viz import plot_city, save_figure
    from uavdqn.world import shortest_path

    city = city_arg(args.city, args.seed)
    out = Path(args.out)
    env = gym.make("uavdqn/PaperCity-v0", city=city, render_mode="rgb_array",
                   max_steps=args.max_steps)
    _, info = env.reset(seed=args.seed)
    pilot = Autopilot(city, env.unwrapped.config.flight)
    t0 = time.perf_counter()
    positions, frames, ret = [info["position"]], [env.render()], 0.0
    counts = np.zeros(9, dtype=int)
    terminated = truncated = False
    while not (terminated or truncated):
        action = pilot.act(info["position"], info["yaw"])
        counts[action] += 1
        _, reward, terminated, truncated, info = env.step(action)
        ret += reward
        positions.append(info["position"])
        frames.append(env.render())
    wall = time.perf_counter() - t0
    outcome = info["event"] if terminated else "timeout"
    planned = shortest_path(city)
    fig = plot_city(city, planned.waypoints, [(np.array(positions), outcome)],
                    title=f"{city.name}: autopilot flight ({outcome}, {info['steps']} steps)")
    map_png = save_figure(fig, out / "map.png")
    views_png = _save_views(frames, out / "views.png")
    print(f"city {city.name}: outcome {outcome} after {info['steps']} steps, return {ret:.0f}")
    print(f"flown {info['path_length']:.1f} m; planner's shortest path {planned.length:.1f} m "
          f"(ratio {info['path_length'] / planned.length:.2f}); straight line "
          f"{city.start_to_destination:.1f} m")
    used = ", ".join(f"{ACTION_NAMES[a]} {c}" for a, c in enumerate(counts) if c)
    print(f"actions: {used}; {info['steps'] / max(wall, 1e-9):.0f} steps/s with rendering")
    print(f"wrote {map_png} and {views_png}")
    return 0 if outcome == "destination" else 1


def _save_views(frames: list, path: Path) -> Path:
    """A strip of four moments of the flight: agent's view beside the chase view."""
    import matplotlib

    from uavdqn.viz import save_figure

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    picks = np.unique(np.linspace(0, len(frames) - 1, 4).round().astype(int))
    fig, axes = plt.subplots(len(picks), 1, figsize=(7.0, 3.1 * len(picks)), dpi=100)
    for ax, k in zip(np.atleast_1d(axes), picks):
        ax.imshow(frames[k])
        ax.set_title(f"step {k}: agent's 84x84 view (left), chase view (right)", fontsize=9)
        ax.axis("off")
    return save_figure(fig, path)
