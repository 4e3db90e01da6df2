"""The ``uavdqn`` argument parser: one subparser per command, each pointing at its
function."""

from __future__ import annotations

import argparse

from uavdqn.cli.common import count, positive_float, seed_int, seed_list
from uavdqn.cli.flying import cmd_envs, cmd_fly, cmd_view
from uavdqn.cli.judging import cmd_bench, cmd_evaluate
from uavdqn.cli.maps import _xyz, cmd_demo, cmd_map_generate, cmd_map_import_osm, cmd_map_show
from uavdqn.cli.training import cmd_ensemble, cmd_report, cmd_select, cmd_sweep, cmd_train
from uavdqn.evaluation.seeds import JUDGED_SEED, SELECTION_SEED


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
    c.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="fly the selection's episodes with this env option on top of the "
                        "run's own, e.g. --set collision_prevention=1.5 to choose among the "
                        "agents with the guard they will fly with")
    c.set_defaults(func=cmd_select)

    n = sub.add_parser("ensemble", help="keep a run's best checkpoints as one kept agent",
                       description="Copy the K best checkpoints of RUN/selection.json (written by "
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
