"""``uavdqn evaluate`` and ``uavdqn bench``: judging agents and baselines."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uavdqn.cli.common import cities_arg, parse_env_options


def cmd_evaluate(args: argparse.Namespace) -> int:
    """``uavdqn evaluate``: greedy metrics of a trained agent, or of a baseline, on the judged
    episodes (or on city files)."""
    import json

    from uavdqn.dqn.loading import greedy_policy
    from uavdqn.evaluation.baselines import baseline
    from uavdqn.evaluation.metrics import evaluate, evaluate_cities
    from uavdqn.fileio import atomic_write_text

    options = parse_env_options(args.set or [])
    cities = cities_arg(args.cities) if args.cities else None
    ckpt = None
    if args.policy == "agent":
        if not args.run:
            raise ValueError("give RUN_OR_CHECKPOINT, or --policy planner / --policy random")
        from uavdqn.dqn.pilot import check_overrides, load_pilot, pilot_env_kwargs

        pilot = load_pilot(args.run)
        check_overrides(pilot.config, options)
        policy, ckpt = greedy_policy(pilot.agent), pilot.source
        env_id = args.env or pilot.env_id
        kwargs, stack = pilot_env_kwargs(pilot.config, env_id), pilot.config.frame_stack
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
    unsaved = None
    if run_dir is not None:  # the result is shown whether or not the flights can be kept
        try:
            atomic_write_text(run_dir / "eval_episodes.json",
                              json.dumps({**header, "checkpoint": ckpt.name,
                                          **result.to_dict(trajectories=True)}))
        except OSError as exc:
            unsaved = (f"uavdqn: could not save the flights to {run_dir / 'eval_episodes.json'} "
                       f"({exc.strerror or exc}); the result above stands")
    if args.json:
        print(json.dumps({**header, **result.to_dict()}))
        if unsaved:
            print(unsaved, file=sys.stderr)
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
    if unsaved:
        print(unsaved, file=sys.stderr)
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


def cmd_bench(args: argparse.Namespace) -> int:
    """``uavdqn bench``: a policy on a frozen suite of tasks."""
    import json

    import uavdqn  # noqa: F401  (registers the envs)
    from uavdqn.bench.policies import make_policy
    from uavdqn.bench.suite import load_suite, markdown_table, run_suite
    from uavdqn.fileio import atomic_write_text

    suite = load_suite(args.suite)
    tasks = [t.strip() for t in args.tasks.split(",")] if args.tasks else None
    policy = make_policy(args.policy, parse_env_options(args.set or []), args.frame_stack)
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
