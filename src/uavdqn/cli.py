"""The ``uavdqn`` command.

Subcommands:
    map generate   generate a city (preset or random difficulty) and save it as JSON
    map show       draw a city from above with the planner's shortest path
    demo           fly the planner-driven autopilot through a city and save pictures
    envs           list the registered environments and their options
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np


def _city_arg(value: str, seed: int | None = None):
    from uavdqn.world import resolve_city

    return resolve_city(value, seed=seed)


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


def cmd_map_show(args: argparse.Namespace) -> int:
    """``uavdqn map show``: draw a city from above."""
    from uavdqn.viz import plot_city, save_figure
    from uavdqn.world import shortest_path

    city = _city_arg(args.city, args.seed)
    path = None if args.no_path else shortest_path(city).waypoints
    out = save_figure(plot_city(city, path), args.out)
    print(f"wrote {out}")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """``uavdqn demo``: the autopilot flies the task; a map and camera frames are saved."""
    import gymnasium as gym

    import uavdqn  # noqa: F401  (registers the envs)
    from uavdqn.render import side_by_side
    from uavdqn.sim.actions import ACTION_NAMES
    from uavdqn.sim.autopilot import Autopilot
    from uavdqn.viz import plot_city, save_figure
    from uavdqn.world import shortest_path

    city = _city_arg(args.city, args.seed)
    out = Path(args.out)
    env = gym.make("uavdqn/PaperCity-v0", city=city, render_mode="rgb_array",
                   max_steps=args.max_steps)
    _, info = env.reset(seed=args.seed)
    pilot = Autopilot(city, env.unwrapped.config.flight_config())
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
    views_png = _save_views(frames, out / "views.png", side_by_side)
    print(f"city {city.name}: outcome {outcome} after {info['steps']} steps, return {ret:.0f}")
    print(f"flown {info['path_length']:.1f} m; planner's shortest path {planned.length:.1f} m "
          f"(ratio {info['path_length'] / planned.length:.2f}); straight line "
          f"{city.start_to_destination:.1f} m")
    used = ", ".join(f"{ACTION_NAMES[a]} {c}" for a, c in enumerate(counts) if c)
    print(f"actions: {used}; {info['steps'] / max(wall, 1e-9):.0f} steps/s with rendering")
    print(f"wrote {map_png} and {views_png}")
    return 0 if outcome == "destination" else 1


def _save_views(frames: list, path: Path, _compose) -> Path:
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


def cmd_envs(args: argparse.Namespace) -> int:
    """``uavdqn envs``: list environments."""
    import dataclasses

    from uavdqn.envs import ENV_IDS, EnvConfig

    for env_id, kwargs in ENV_IDS.items():
        print(f"{env_id}: {kwargs}")
    print("\noptions (gymnasium.make(id, **options)):")
    for f in dataclasses.fields(EnvConfig):
        print(f"  {f.name} = {f.default!r}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``uavdqn`` command."""
    from uavdqn.world import PRESETS

    parser = argparse.ArgumentParser(
        prog="uavdqn",
        description="UAVs learn with Deep Q-Networks to fly through 3D cities.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
               "  uavdqn demo                                   fly the paper city, save pictures\n"
               "  uavdqn map generate --preset medium --seed 3 --out city.json\n"
               "  uavdqn map show city.json --out city.png",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p_map = sub.add_parser("map", help="generate or draw city maps")
    map_sub = p_map.add_subparsers(dest="map_command", required=True, metavar="ACTION")
    g = map_sub.add_parser("generate", help="generate a city and save it as uavdqn.city/1 JSON")
    g.add_argument("--preset", choices=PRESETS, default="medium",
                   help="fixed city or random-city difficulty (default: medium)")
    g.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    g.add_argument("--name", help="name stored in the file (default: PRESET-SEED)")
    g.add_argument("--out", required=True, help="output JSON path")
    g.set_defaults(func=cmd_map_generate)
    s = map_sub.add_parser("show", help="draw a city from above with the planner's path")
    s.add_argument("city", help="city file, fixed preset (paper, tiny) or difficulty")
    s.add_argument("--out", required=True, help="output PNG path")
    s.add_argument("--seed", type=int, default=0, help="seed when CITY is a difficulty")
    s.add_argument("--no-path", action="store_true", help="do not plan and draw the path")
    s.set_defaults(func=cmd_map_show)

    d = sub.add_parser("demo", help="fly the planner-driven autopilot and save pictures")
    d.add_argument("--city", default="paper",
                   help="city file, fixed preset or difficulty (default: paper)")
    d.add_argument("--seed", type=int, default=0, help="seed (default: 0)")
    d.add_argument("--max-steps", type=int, default=400, help="step limit (default: 400)")
    d.add_argument("--out", default="demo", help="output folder (default: demo)")
    d.set_defaults(func=cmd_demo)

    e = sub.add_parser("envs", help="list the registered environments and their options")
    e.set_defaults(func=cmd_envs)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``uavdqn`` command."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError, RuntimeError) as exc:
        print(f"uavdqn: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
