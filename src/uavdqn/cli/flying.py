"""``uavdqn fly|view|envs``: videos of flights, the 3D viewer, the registered envs."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from uavdqn.cli.common import city_arg


def _fly_policy(args: argparse.Namespace):
    """(policy for viz.video.fly_episodes, env id, env options, frame stack)."""
    from uavdqn.sim.autopilot import Autopilot

    if args.policy == "agent":
        if not args.run:
            raise ValueError("give RUN_OR_CHECKPOINT, or --policy planner / --policy random")
        from uavdqn.dqn.loading import greedy_policy
        from uavdqn.dqn.pilot import load_pilot, pilot_env_kwargs

        pilot = load_pilot(args.run)
        cfg, greedy = pilot.config, greedy_policy(pilot.agent)

        def act(envs, frames, goal, info):
            return int(greedy(frames, goal)[0])

        env_id = args.env or cfg.env_id
        return act, env_id, pilot_env_kwargs(cfg, env_id), cfg.frame_stack
    if args.policy == "random":
        rng = np.random.default_rng(args.seed)
        return (lambda envs, frames, goal, info: int(rng.integers(9))), \
            args.env or "uavdqn/PaperCity-v0", {}, 4
    pilots: dict[int, Autopilot] = {}

    def plan(envs, frames, goal, info):
        city = envs.unwrapped.cities[0]
        if id(city) not in pilots:
            pilots.clear()
            pilots[id(city)] = Autopilot(city, envs.unwrapped.config.flight)
        return pilots[id(city)].act(info["position"][0], info["yaw"][0],
                                    envs.unwrapped.flight_state(0))

    return plan, args.env or "uavdqn/PaperCity-v0", {}, 4


def cmd_fly(args: argparse.Namespace) -> int:
    """``uavdqn fly``: record flights as a video and a flights file for ``uavdqn view``."""
    import uavdqn  # noqa: F401
    from uavdqn.viz.flights import write_flights
    from uavdqn.viz.video import fly_episodes, write_video

    policy, env_id, kwargs, stack = _fly_policy(args)
    if args.city:
        kwargs.update(city=city_arg(args.city, args.seed), difficulty=None)
    frames, flights = fly_episodes(env_id, kwargs, policy, args.episodes, args.seed, stack)
    video = write_video(frames, args.video, fps=args.fps)
    record = write_flights(Path(args.video).with_suffix(".flights.json"), env_id, args.policy,
                           flights)
    for k, fl in enumerate(flights):
        print(f"episode {k + 1}: {fl.outcome} after {fl.steps} steps, {fl.path_length:.1f} m")
    print(f"wrote {video} ({len(frames)} frames) and {record} (uavdqn view {record})")
    return 0


def _view_source(args: argparse.Namespace):
    """(city, flights, title) for ``uavdqn view``: a run folder, a flights file or a city."""
    from uavdqn.viz.flights import is_flights_file, read_flights, run_flights

    src = Path(args.source)
    if src.is_dir():
        return run_flights(src, args.max_flights)
    data = is_flights_file(src)
    if data is not None:
        return read_flights(src, data, args.max_flights)
    return city_arg(args.source, args.seed), [], None


def cmd_view(args: argparse.Namespace) -> int:
    """``uavdqn view``: write the 3D viewer page."""
    from uavdqn.viz.viewer import city_figure, write_viewer
    from uavdqn.world import shortest_path

    city, flights, title = _view_source(args)
    path = shortest_path(city)
    fig = city_figure(city, path.waypoints if path.reachable else None, flights, title)
    out = write_viewer(fig, args.out)
    print(f"wrote {out}: {city.name} with {len(flights)} flights; open it in a browser")
    return 0


def cmd_envs(args: argparse.Namespace) -> int:
    """``uavdqn envs``: list environments."""

    from uavdqn.envs import ENV_IDS, MAX_STEPS, EnvConfig

    for env_id, kwargs in ENV_IDS.items():
        print(f"{env_id}: {kwargs}, max_episode_steps {MAX_STEPS[env_id]}")
    print("\noptions (gymnasium.make(id, **options)):")
    for name, default in EnvConfig.options().items():
        print(f"  {name} = {default!r}")
    return 0
