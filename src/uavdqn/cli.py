"""The ``uavdqn`` command.

Subcommands:
    train          train a DQN agent (default: the paper's task)
    evaluate       greedy evaluation of a trained agent or a baseline (planner, random)
    select         pick a run's agent again on a second, larger evaluation
    ensemble       keep a run's best selected agents as one (mean Q-values)
    report         the paper's Figures 4 and 5 and learning curves of a run (or a sweep)
    sweep          many seeds and settings as Ray Tune trials, with IQM and bootstrap CIs
    map generate   generate a city (preset or random difficulty) and save it as JSON
    map show       draw a city from above with the planner's shortest path
    demo           fly the planner-driven autopilot through a city and save pictures
    fly            record a video of a trained agent, the planner or random actions
    view           an interactive 3D view of a city and flights (one HTML file)
    envs           list the registered environments and their options
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from uavdqn.evaluation.seeds import JUDGED_SEED, SELECTION_SEED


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

    city = _city_arg(args.city, args.seed)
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

    city = _city_arg(args.city, args.seed)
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


def cmd_train(args: argparse.Namespace) -> int:
    """``uavdqn train``: train, show progress, end with a summary."""
    from uavdqn.dqn.config import TrainConfig
    from uavdqn.dqn.trainer import train

    if args.resume:
        if not args.out:
            raise ValueError("--resume needs --out RUN_FOLDER (the run to continue)")
        cfg_path = Path(args.out) / "config.yaml"
        if not cfg_path.exists():
            raise ValueError(f"{args.out} has no config.yaml: is it a run folder?")
        cfg = TrainConfig.load(str(cfg_path), args.overrides)
    else:
        cfg = TrainConfig.load(args.config, args.overrides)
    out = Path(args.out or f"runs/{Path(args.config).stem}-{time.strftime('%Y%m%d-%H%M%S')}")
    print(f"training {cfg.env_id} for {cfg.total_steps:,} steps with {cfg.num_envs} UAVs; "
          f"run folder {out}")
    result = train(cfg, out, resume=args.resume, progress=not args.no_progress)
    minutes = result.wall_time / 60
    if result.interrupted:
        print(f"interrupted at step {result.global_step:,} after {minutes:.1f} min; checkpoint "
              f"saved. Continue with: uavdqn train --out {out} --resume")
        return 130
    ev = result.final_eval
    why = f" (stopped early: evaluation reached {cfg.stop_success_rate:.0%} success)" \
        if result.stopped_early else ""
    print(f"done: {result.global_step:,} env steps in {minutes:.1f} min{why}")
    if ev is not None:
        print(f"greedy evaluation over {ev.episodes} episodes: success {ev.success_rate:.1%}, "
              f"failure (collision) {ev.failure_rate:.1%}, timeout {ev.timeout_rate:.1%}, "
              f"path / shortest path {ev.path_ratio:.2f}")
    sel = result.selection
    if sel is not None:
        row = sel.winner_row
        print(f"selected agent ({sel.winner}, step {row['global_step']:,}) on {sel.episodes} "
              f"fresh episodes: success {row['success_rate']:.1%}, failure "
              f"{row['failure_rate']:.1%}; in {out}/checkpoints/selected")
        if sel.ensemble is not None:
            print(f"ensemble of the {len(sel.ensemble['members'])} best on the same episodes: "
                  f"success {sel.ensemble['success_rate']:.1%}, failure "
                  f"{sel.ensemble['failure_rate']:.1%}; in {out}/checkpoints/ensemble")
        print(f"kept agent: {sel.kept} (uavdqn evaluate {out} judges it)")
    print(f"saved in {out}; best evaluated agent in {out}/checkpoints/best "
          f"(report: uavdqn report {out})")
    return 0


def cmd_select(args: argparse.Namespace) -> int:
    """``uavdqn select``: re-evaluate a run's candidate agents and keep the best."""
    from uavdqn.dqn.selection import select

    print(f"evaluating the candidates of {args.run} on {args.episodes} greedy episodes each")
    sel = select(args.run, args.episodes, seed=args.seed, num_envs=args.envs, log=print,
                 ensemble=args.ensemble)
    row = sel.winner_row
    print(f"selected {sel.winner} (success {row['success_rate']:.1%}, failure "
          f"{row['failure_rate']:.1%}, seed {sel.seed}); copied to {sel.path}; table in "
          f"{Path(args.run) / 'selection.json'}")
    if sel.ensemble is not None:
        print(f"ensemble of {', '.join(sel.ensemble['members'])} in "
              f"{Path(args.run) / 'checkpoints' / 'ensemble'}")
    print(f"kept agent (the better of the two on these episodes): {sel.kept}")
    return 0


def cmd_ensemble(args: argparse.Namespace) -> int:
    """``uavdqn ensemble``: keep a run's best selected agents as one (no new evaluation)."""
    from uavdqn.dqn.ensemble import read_manifest, write_ensemble

    out = write_ensemble(args.run, args.members)
    print(f"ensemble of {', '.join(read_manifest(out)['members'])} in {out}")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    """``uavdqn evaluate``: greedy metrics of a trained agent, or of a baseline, on the judged
    episodes (or on city files)."""
    import json

    from uavdqn.dqn.loading import greedy_policy, kept_agent, load_agent
    from uavdqn.evaluation.baselines import baseline
    from uavdqn.evaluation.metrics import evaluate, evaluate_cities
    from uavdqn.fileio import atomic_write_text

    options = _parse_env_options(args.set or [])
    cities = _cities_arg(args.cities) if args.cities else None
    ckpt = None
    if args.policy == "agent":
        if not args.run:
            raise ValueError("give RUN_OR_CHECKPOINT, or --policy planner / --policy random")
        from uavdqn.dqn.pilot import pilot_env_kwargs

        agent, cfg, ckpt = load_agent(kept_agent(args.run))
        policy = greedy_policy(agent)
        env_id = args.env or cfg.env_id
        kwargs, stack = pilot_env_kwargs(cfg, env_id), cfg.frame_stack
    else:
        if args.run:
            raise ValueError(f"--policy {args.policy} flies without an agent: drop "
                             f"{args.run!r}, or use --policy agent")
        policy, env_id, kwargs, stack = baseline(args.policy), \
            args.env or "uavdqn/PaperCity-v0", {}, 4
    kwargs.update(options)
    if cities is not None:
        result = evaluate_cities(policy, env_id, [c for _, c in cities], args.episodes,
                                 args.envs, seed=args.seed, frame_stack=stack,
                                 env_kwargs=kwargs, record=True)
    else:
        result = evaluate(policy, env_id, args.episodes, args.envs, seed=args.seed,
                          frame_stack=stack, env_kwargs=kwargs, record=True)
    header = {"checkpoint": str(ckpt) if ckpt else None, "policy": args.policy,
              "env_id": env_id, "env_options": options, "seed": args.seed,
              "cities": [name for name, _ in cities] if cities is not None else None}
    run_dir = ckpt.parent.parent if ckpt is not None and ckpt.parent.name == "checkpoints" \
        else None
    if run_dir is not None:
        atomic_write_text(run_dir / "eval_episodes.json",
                          json.dumps({**header, "checkpoint": ckpt.name,
                                      **result.to_dict(trajectories=True)}))
    if args.json:
        print(json.dumps({**header, **result.to_dict()}))
        return 0
    extra = f" with {options}" if options else ""
    where = f"{len(cities)} city files" if cities else env_id
    who = f"checkpoint {ckpt}" if ckpt else f"the {args.policy} baseline"
    print(f"{where}{extra}, {result.episodes} episodes from seed {args.seed}, {who}")
    print(f"  success rate            {result.success_rate:7.1%}")
    print(f"  failure (collision)     {result.failure_rate:7.1%}  {result.collided_with}")
    if result.collision_actions:
        print(f"  collisions by action    {result.collision_actions}")
    print(f"  timeout rate            {result.timeout_rate:7.1%}")
    print(f"  SPL                     {result.spl:7.3f}  (success weighted by path length)")
    print(f"  mean steps              {result.mean_steps:7.1f}")
    print(f"  mean path length        {result.mean_path_length:7.1f} m")
    print(f"  path / shortest path    {result.path_ratio:7.2f}  (successful episodes)")
    if cities is not None:
        missed = _missed_files(result.flights, header["cities"])
        print(f"  files not reached       {missed or 'none'}")
    return 0


def _missed_files(flights: list[dict], names: list[str], most: int = 8) -> str:
    """The city files with a flight that did not arrive, each with what happened to its
    flights (``walls-3.json: 2 timeout``), the worst first, at most ``most`` of them."""
    from collections import Counter

    missed: dict[str, Counter] = {}
    for f in flights:
        if f["outcome"] != "destination":
            what = f"{f['fatal_action']} into a {f['collided_with']}" \
                if f["outcome"] == "collision" else "timeout"
            missed.setdefault(names[f["city"]], Counter())[what] += 1
    worst = sorted(missed.items(), key=lambda kv: -sum(kv[1].values()))
    text = "; ".join(f"{name}: " + ", ".join(f"{n} {what}" for what, n in c.items())
                     for name, c in worst[:most])
    return text + (f"; and {len(worst) - most} more" if len(worst) > most else "")


def _cities_arg(pattern: str) -> list[tuple[str, object]]:
    """(name, City) of each city file in a folder (``*.json``) or matching a glob pattern."""
    import glob

    from uavdqn.world import City

    root = Path(pattern)
    paths = sorted(root.glob("*.json")) if root.is_dir() else \
        sorted(Path(p) for p in glob.glob(pattern))
    if not paths:
        raise ValueError(f"--cities {pattern!r}: no city files there (give a folder of .json "
                         "files or a glob such as 'cities/*.json')")
    return [(p.name, City.load(p)) for p in paths]


def count(text: str) -> int:
    """An argparse type: a whole number >= 1 (``--episodes 0`` is refused at parse time)."""
    value = _whole(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def seed_int(text: str) -> int:
    """An argparse type: a whole number >= 0 (seeds, ensemble sizes)."""
    value = _whole(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be 0 or more, got {value}")
    return value


def seed_list(text: str) -> list[int]:
    """An argparse type: comma-separated distinct seeds, each a whole number >= 0."""
    parts = [p.strip() for p in text.split(",")]
    seeds = []
    for p in parts:
        if not p.isdigit():
            raise argparse.ArgumentTypeError(
                f"{text!r}: each seed must be a whole number >= 0, comma-separated (got {p!r})")
        seeds.append(int(p))
    if len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"{text!r}: a seed is given twice; each trial needs "
                                         "its own seed")
    return seeds


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be greater than 0, got {text}")
    return value


def _whole(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None


def _parse_env_options(items: list[str]) -> dict:
    """``KEY=VALUE`` environment options (values parsed as YAML, numbers by the option's type)
    as a dict; an unknown option is refused with the list of valid ones."""

    from uavdqn.dqn.config import coerce_value, parse_key_values
    from uavdqn.envs.config import EnvConfig

    valid = EnvConfig.options()
    options = parse_key_values(items, label="--set")
    for key in options:
        if key not in valid:
            raise ValueError(f"--set: {key!r} is not an environment option; valid options "
                             f"are {sorted(valid)}")
    return {k: coerce_value(valid[k], v) for k, v in options.items()}


def cmd_bench(args: argparse.Namespace) -> int:
    """``uavdqn bench``: a policy on a frozen suite of tasks."""
    import json

    import uavdqn  # noqa: F401  (registers the envs)
    from uavdqn.bench.policies import make_policy
    from uavdqn.bench.suite import load_suite, markdown_table, run_suite
    from uavdqn.fileio import atomic_write_text

    suite = load_suite(args.suite)
    tasks = [t.strip() for t in args.tasks.split(",")] if args.tasks else None
    policy = make_policy(args.policy, _parse_env_options(args.set or []), args.frame_stack)
    out = Path(args.out) if args.out else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)  # refuse an unwritable place before flying
    result = run_suite(suite, policy, args.envs, tasks,
                       log=None if args.json else print)
    table = markdown_table(result)
    if out is not None:
        atomic_write_text(out / "results.json", json.dumps(result, indent=1) + "\n")
        atomic_write_text(out / "results.md", table)
    print(json.dumps(result) if args.json else table, end="" if not args.json else "\n")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """``uavdqn sweep``: seeds x a grid of settings as Ray Tune trials."""
    from uavdqn.sweep.tune import SweepSpec, parse_grid, run_sweep

    spec = SweepSpec(config=args.config, seeds=list(args.seeds), grid=parse_grid(args.grid or []),
                     overrides=list(args.overrides), cpus_per_trial=args.cpus_per_trial,
                     judged_episodes=args.judged_episodes)
    if not args.resume:
        spec.check()  # refuse a bad grid before Ray starts or anything is written
    result = run_sweep(spec, Path(args.out), address=args.address, resume=args.resume)
    print(f"{len(result['trials'])} trials in {args.out}")
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    """``uavdqn report``: figures of a run, or of a sweep (curves per setting)."""
    from uavdqn.evaluation.figures import figure4, figure5, learning_curves

    run = Path(args.run)
    if (run / "sweep.json").is_file():
        from uavdqn.sweep.report import sweep_curves

        out = Path(args.out or run / "figures")
        print(f"wrote {sweep_curves(run, out / 'learning_curves.png')} and "
              f"{run / 'results.md'}")
        return 0
    if not (run / "episodes.csv").exists():
        raise ValueError(f"{run} has no episodes.csv: is it a run folder?")
    out = Path(args.out or run / "figures")
    made = [figure4(run, out / "figure4_success_per_interval.png", args.interval,
                    args.step_interval),
            figure5(run, out / "figure5_failure_rate.png", args.window),
            learning_curves(run, out / "learning_curves.png")]
    for p in made:
        print(f"wrote {p}")
    config = run / "config.yaml"
    if config.is_file():
        from uavdqn.dqn.config import TrainConfig
        from uavdqn.evaluation.figures import late_swing, selection_swing

        for swing in (late_swing(run, TrainConfig.load(str(config)).eval_episodes),
                      selection_swing(run)):
            if swing is not None:
                print(swing.describe())
    return 0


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
        kwargs.update(city=_city_arg(args.city, args.seed), difficulty=None)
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
        city = _city_arg(options.get("city", "paper") if isinstance(options.get("city", "paper"),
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
    return _city_arg(args.source, args.seed), [], None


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
    g = map_sub.add_parser("generate", help="generate a city and save it as city JSON")
    g.add_argument("--preset", choices=PRESETS, default="medium",
                   help="fixed city or random-city difficulty (default: medium)")
    g.add_argument("--seed", type=seed_int, default=0, help="random seed (default: 0)")
    g.add_argument("--name", help="name stored in the file (default: PRESET-SEED)")
    g.add_argument("--out", required=True, help="output JSON path")
    g.set_defaults(func=cmd_map_generate)
    o = map_sub.add_parser("import-osm", help="a city from an OpenStreetMap .osm.pbf extract "
                           "(needs the osm extra)")
    o.add_argument("file", help="the .osm.pbf extract")
    o.add_argument("--out", required=True, help="output city .json")
    o.add_argument("--bbox", metavar="W,S,E,N", help="cut out this box, in degrees")
    o.add_argument("--size", type=positive_float, metavar="METRES",
                   help="keep a square of this side round the centre of the data")
    o.add_argument("--seed", type=seed_int, default=0,
                   help="seed of the park trees and the route (default: 0)")
    o.add_argument("--name", help="name stored in the file (default: the file's stem)")
    o.add_argument("--start", type=_xyz, metavar="X,Y,Z", help="start point, in the map's metres")
    o.add_argument("--destination", type=_xyz, metavar="X,Y,Z", help="destination point")
    o.set_defaults(func=cmd_map_import_osm)
    s = map_sub.add_parser("show", help="draw a city from above with the planner's path")
    s.add_argument("city", help="city file, fixed preset (paper, tiny, helsinki) or difficulty")
    s.add_argument("--out", required=True, help="output PNG path")
    s.add_argument("--seed", type=seed_int, default=0, help="seed when CITY is a difficulty")
    s.add_argument("--no-path", action="store_true", help="do not plan and draw the path")
    s.set_defaults(func=cmd_map_show)

    d = sub.add_parser("demo", help="fly the planner-driven autopilot and save pictures")
    d.add_argument("--city", default="paper",
                   help="city file, fixed preset or difficulty (default: paper)")
    d.add_argument("--seed", type=seed_int, default=0, help="seed (default: 0)")
    d.add_argument("--max-steps", type=count, default=400, help="step limit (default: 400)")
    d.add_argument("--out", default="demo", help="output folder (default: demo)")
    d.set_defaults(func=cmd_demo)

    t = sub.add_parser("train", help="train a DQN agent (default: the paper's task)",
                       description="Train a DQN agent. Any config field can be overridden with "
                                   "key=value, e.g. uavdqn train total_steps=50000 lr=3e-4")
    t.add_argument("--config", default="paper",
                   help="shipped config (paper, random-city, tiny) or a YAML file "
                        "(default: paper)")
    t.add_argument("--out", help="run folder (default: runs/CONFIG-TIMESTAMP)")
    t.add_argument("--resume", action="store_true",
                   help="continue the run in --out from its latest checkpoint")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.add_argument("overrides", nargs="*", metavar="key=value", help="config overrides")
    t.set_defaults(func=cmd_train)

    v = sub.add_parser("evaluate", help="greedy evaluation of a trained agent or a baseline")
    v.add_argument("run", nargs="?", metavar="RUN_OR_CHECKPOINT",
                   help="run folder (its kept agent, else its latest checkpoint), checkpoint "
                        "or ensemble folder, or pretrained:NAME")
    v.add_argument("--policy", choices=["agent", "planner", "random"], default="agent",
                   help="agent (default), or a baseline flown on the same episodes: the "
                        "planner's autopilot or random actions")
    v.add_argument("--env", help="environment id (default: the agent's, or PaperCity-v0)")
    v.add_argument("--cities", metavar="DIR_OR_GLOB",
                   help="fly these city files (start and destination from each), the "
                        "episodes spread over them")
    v.add_argument("--episodes", type=count, default=100, help="episodes (default: 100)")
    v.add_argument("--envs", type=count, default=4,
                   help="parallel envs (default: 4); the starts flown depend on --seed and "
                        "--envs together, so compare results at the same pair")
    v.add_argument("--seed", type=seed_int, default=JUDGED_SEED,
                   help=f"first env seed (default: {JUDGED_SEED}, the judged episodes: apart "
                        "from training, the in-training evaluations and the selection)")
    v.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="environment option for this evaluation, repeatable, e.g. "
                        "--set start_jitter=2 --set yaw_jitter_deg=15")
    v.add_argument("--json", action="store_true", help="print the result as JSON")
    v.set_defaults(func=cmd_evaluate)

    b = sub.add_parser("bench", help="a policy on a frozen benchmark suite: success, "
                       "collisions, timeouts and SPL per task")
    b.add_argument("policy", metavar="POLICY",
                   help="run, checkpoint, pretrained:NAME, planner, random, an SB3 .zip, or "
                        "module:function (a callable from observations to actions)")
    b.add_argument("--suite", default="v1", help="the suite (default: v1; smoke is short)")
    b.add_argument("--tasks", help="comma-separated task names (default: all)")
    b.add_argument("--envs", type=count, default=4, help="parallel envs (default: 4)")
    b.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="env option for every task (the sensors an external policy needs)")
    b.add_argument("--frame-stack", type=count, default=4,
                   help="frames an SB3 model or callable is given (default: 4)")
    b.add_argument("--json", action="store_true", help="print the result as one JSON line")
    b.add_argument("--out", help="write results.json and results.md into this folder")
    b.set_defaults(func=cmd_bench)

    c = sub.add_parser("select", help="pick a run's agent by a second, larger evaluation",
                       description="Evaluate every agent a run saved (its periodic "
                                   "checkpoints, the candidate-* ones kept with select_top, "
                                   "else best) on fresh greedy episodes and copy the winner "
                                   "to RUN/checkpoints/selected.")
    c.add_argument("run", help="run folder")
    c.add_argument("--episodes", type=count, default=200, help="episodes each (default: 200)")
    c.add_argument("--seed", type=seed_int, default=SELECTION_SEED,
                   help=f"first env seed (default: {SELECTION_SEED}, apart from the in-training "
                        f"evaluations and from evaluate's {JUDGED_SEED})")
    c.add_argument("--envs", type=count, default=4,
                   help="parallel envs (default: 4); with --seed it fixes the starts flown")
    c.add_argument("--ensemble", type=seed_int, default=3, metavar="K",
                   help="also keep the K best as one agent flying their mean Q-values in "
                        "RUN/checkpoints/ensemble, evaluated on the same episodes and kept "
                        "if it beats the winner (default: 3; 0: none)")
    c.set_defaults(func=cmd_select)

    n = sub.add_parser("ensemble", help="keep a run's best selected agents as one",
                       description="Copy the K best agents of RUN/selection.json (written by "
                                   "uavdqn select) to RUN/checkpoints/ensemble, one agent "
                                   "that flies their mean Q-values. Nothing is evaluated.")
    n.add_argument("run", help="run folder")
    n.add_argument("--members", type=count, default=3, help="agents (default: 3)")
    n.set_defaults(func=cmd_ensemble)

    w_ = sub.add_parser("sweep", help="many seeds and settings as Ray Tune trials "
                        "(pip install -e \".[sweep]\")")
    w_.add_argument("--config", default="paper", help="shipped config name or YAML file")
    w_.add_argument("--seeds", type=seed_list, default=[0, 1, 2],
                    help="comma-separated distinct seeds (default: 0,1,2)")
    w_.add_argument("--grid", action="append", metavar="KEY=V1,V2",
                    help="a config field and its values, repeatable; every combination runs")
    w_.add_argument("--out", required=True, help="sweep folder")
    w_.add_argument("--address", help="Ray cluster (auto or HOST:PORT; default: a local Ray)")
    w_.add_argument("--cpus-per-trial", type=count, default=1,
                    help="CPUs (and threads) per trial (default: 1)")
    w_.add_argument("--judged-episodes", type=count, default=100,
                    help="episodes judging each trial's kept and final agents (default: 100)")
    w_.add_argument("--resume", action="store_true", help="continue an interrupted sweep")
    w_.add_argument("overrides", nargs="*", metavar="key=value", help="config overrides")
    w_.set_defaults(func=cmd_sweep)

    r = sub.add_parser("report", help="the paper's Figures 4 and 5 and learning curves")
    r.add_argument("run", help="run folder")
    r.add_argument("--out", help="output folder (default: RUN/figures)")
    r.add_argument("--interval", type=positive_float, default=2500.0,
                   help="Figure 4 wall-clock interval in seconds (default: 2500, the paper's)")
    r.add_argument("--step-interval", type=positive_float, default=None,
                   help="Figure 4 env-step interval (default: about a tenth of the run)")
    r.add_argument("--window", type=count, default=20,
                   help="Figure 5 episodes per bar (default: 20)")
    r.set_defaults(func=cmd_report)

    f = sub.add_parser("fly", help="record a video of a trained agent, the planner or random")
    f.add_argument("run", nargs="?", metavar="RUN_OR_CHECKPOINT",
                   help="trained agent (run folder or checkpoint)")
    f.add_argument("--policy", choices=["agent", "planner", "random"], default=None,
                   help="who flies (default: agent if RUN_OR_CHECKPOINT is given, else planner)")
    f.add_argument("--env", help="environment id (default: the agent's, or PaperCity-v0)")
    f.add_argument("--city", help="fly this city file or preset instead")
    f.add_argument("--seed", type=seed_int, default=0, help="seed of the first episode")
    f.add_argument("--episodes", type=count, default=1, help="episodes to record (default: 1)")
    f.add_argument("--fps", type=count, default=8, help="video frames per second (default: 8)")
    f.add_argument("--video", required=True, help="output .mp4 or .gif")
    f.set_defaults(func=cmd_fly)

    w = sub.add_parser("view", help="interactive 3D view of a city and flights (HTML)")
    w.add_argument("source", metavar="CITY_OR_RUN",
                   help="city file, preset, difficulty, .flights.json from uavdqn fly, or run")
    w.add_argument("--out", required=True, help="output .html")
    w.add_argument("--seed", type=seed_int, default=0, help="seed when the source is a difficulty")
    w.add_argument("--max-flights", type=count, default=20, help="flights to draw (default: 20)")
    w.set_defaults(func=cmd_view)

    e = sub.add_parser("envs", help="list the registered environments and their options")
    e.set_defaults(func=cmd_envs)
    return parser


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Show a warning as one line (``uavdqn: note: ...``), without the source line."""
    print(f"uavdqn: note: {message}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``uavdqn`` command."""
    from gymnasium import error as gym_error

    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse printed its usage and one error line (or --help)
        return int(exc.code or 0)
    if getattr(args, "command", None) == "fly" and args.policy is None:
        args.policy = "agent" if args.run else "planner"
    try:
        from uavdqn.runtime import configure_threads

        configure_threads()  # UAVDQN_THREADS or all usable cores; train applies its own
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warning
            return int(args.func(args) or 0)
    except (ValueError, OSError, RuntimeError, MemoryError, KeyError, gym_error.Error) as exc:
        # bad input, a missing or unwritable path, a full disk: one line, never a traceback
        message = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        if isinstance(exc, gym_error.NameNotFound | gym_error.VersionNotFound
                      | gym_error.NamespaceNotFound):
            from uavdqn.envs import ENV_IDS

            message = f"{message.rstrip('.')}; uavdqn's environments are {list(ENV_IDS)}"
        message = message or f"{type(exc).__name__} with no message (please report it)"
        where = f" ({exc.filename})" if isinstance(exc, OSError) and exc.filename else ""
        print(f"uavdqn: error: {message}{where}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
