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
        from uavdqn.dqn.loading import greedy_policy, kept_agent, load_agent
        from uavdqn.dqn.pilot import pilot_env_kwargs

        agent, cfg, _ = load_agent(kept_agent(args.run))
        greedy = greedy_policy(agent)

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
    import json

    import uavdqn  # noqa: F401
    from uavdqn.fileio import atomic_write_text
    from uavdqn.viz.video import fly_episodes, write_video

    policy, env_id, kwargs, stack = _fly_policy(args)
    if args.city:
        kwargs.update(city=city_arg(args.city, args.seed), difficulty=None)
    frames, flights = fly_episodes(env_id, kwargs, policy, args.episodes, args.seed, stack)
    video = write_video(frames, args.video, fps=args.fps)
    record = Path(args.video).with_suffix(".flights.json")
    atomic_write_text(record, json.dumps({
        "format": "uavdqn.flights/1", "env_id": env_id, "policy": args.policy,
        "flights": [{**fl.to_dict(), "city": fl.city.to_dict()} for fl in flights]}))
    for k, fl in enumerate(flights):
        print(f"episode {k + 1}: {fl.outcome} after {fl.steps} steps, {fl.path_length:.1f} m")
    print(f"wrote {video} ({len(frames)} frames) and {record} (uavdqn view {record})")
    return 0


def _view_source(args: argparse.Namespace):
    """(city, flights, title) for ``uavdqn view``."""
    import json


    src = Path(args.source)
    if src.is_dir():
        from uavdqn.dqn.config import TrainConfig
        from uavdqn.envs import ENV_IDS

        if not (src / "config.yaml").exists():
            raise ValueError(f"{src} is not a run folder (no config.yaml)")
        cfg = TrainConfig.load(str(src / "config.yaml"))
        options = {**ENV_IDS.get(cfg.env_id, {}), **cfg.env_kwargs}
        if options.get("difficulty"):
            raise ValueError("this run flies a new random city every episode: record flights "
                             "with uavdqn fly and view the .flights.json file")
        city = city_arg(options.get("city", "paper") if isinstance(options.get("city", "paper"),
                                                                     str) else "paper")
        flights = []
        ev = src / "eval_episodes.json"
        if ev.exists():
            data = json.loads(ev.read_text())
            flights = [{"positions": p, "outcome": o}
                       for p, o in zip(data.get("trajectories", []), data.get("outcomes", []))]
        return city, flights[: args.max_flights], f"{src.name}: evaluation flights"
    if src.suffix == ".json" and src.exists():
        try:
            data = json.loads(src.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"{src}: not a JSON file ({exc})") from None
        if isinstance(data, dict) and data.get("format") == "uavdqn.flights/1":
            return _flights_source(src, data, args.max_flights)
    return city_arg(args.source, args.seed), [], None


def _flights_source(src: Path, data: dict, max_flights: int):
    """(city, flights, title) of a ``uavdqn.flights/1`` file, refused in one line when a
    field is missing or malformed."""
    from uavdqn.world import City, CityFormatError

    try:
        flights = data["flights"]
        if not isinstance(flights, list) or not flights:
            raise ValueError("it holds no flights")
        city = City.from_dict(flights[0]["city"])
        same = [f for f in flights if f["city"] == flights[0]["city"]]
        for k, f in enumerate(same):
            positions = np.asarray(f["positions"], dtype=float)
            if positions.ndim != 2 or positions.shape[1] != 3 or len(positions) == 0:
                raise ValueError(f"flights[{k}].positions must be a list of [x, y, z]")
    except (KeyError, TypeError, IndexError) as exc:
        raise ValueError(f"{src}: not a valid uavdqn.flights/1 file (missing or malformed "
                         f"{exc})") from None
    except (ValueError, CityFormatError) as exc:
        raise ValueError(f"{src}: not a valid uavdqn.flights/1 file ({exc})") from None
    return city, same[:max_flights], f"{city.name}: {data.get('policy')} flights"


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
