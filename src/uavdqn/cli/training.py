"""``uavdqn train|select|ensemble|sweep|report``: runs, their kept agents, sweeps."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from uavdqn.cli.common import parse_env_options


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
        saved = TrainConfig.load(str(cfg_path))
        cfg = TrainConfig.load(str(cfg_path), args.overrides) if args.overrides else saved
        before = saved.to_dict()
        changed = {k: v for k, v in cfg.to_dict().items() if before[k] != v}
        if changed:  # say which settings the resumed run changes, never silently
            print("resuming with " + ", ".join(f"{k}={v!r} (was {before[k]!r})"
                                               for k, v in changed.items()))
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
    if result.selection is not None:
        _print_selection(result.selection, Path(out))
    print(f"saved in {out}; best evaluated agent in {out}/checkpoints/best "
          f"(report: uavdqn report {out})")
    return 0


def cmd_select(args: argparse.Namespace) -> int:
    """``uavdqn select``: re-evaluate a run's candidate agents and keep the best."""
    from uavdqn.dqn.selection import select

    options = parse_env_options(args.set or [])
    extra = f" with {options}" if options else ""
    print(f"evaluating the candidates of {args.run} on {args.episodes} greedy episodes "
          f"each{extra}")
    sel = select(args.run, args.episodes, seed=args.seed, num_envs=args.envs, log=print,
                 ensemble=args.ensemble, env_options=options)
    _print_selection(sel, Path(args.run))
    return 0


def _print_selection(sel, run: Path) -> None:
    """What a selection chose (by ``train``'s end or by ``select``): the best checkpoint, the
    ensemble of the best if one was made, and the kept agent."""
    row = sel.winner_row
    print(f"best checkpoint ({sel.winner}, step {row['global_step']:,}) on {sel.episodes} "
          f"fresh episodes from seed {sel.seed}: success {row['success_rate']:.1%}, failure "
          f"{row['failure_rate']:.1%}; in {sel.path}; table in {run / 'selection.json'}")
    if sel.ensemble is not None:
        print(f"ensemble of {', '.join(sel.ensemble['members'])} on the same episodes: "
              f"success {sel.ensemble['success_rate']:.1%}, failure "
              f"{sel.ensemble['failure_rate']:.1%}; in {run / 'checkpoints' / 'ensemble'}")
    print(f"kept agent: {sel.kept} (uavdqn evaluate {run} judges it)")


def cmd_ensemble(args: argparse.Namespace) -> int:
    """``uavdqn ensemble``: keep a run's best selected agents as one (no new evaluation)."""
    from uavdqn.dqn.ensemble import read_manifest, write_ensemble

    out = write_ensemble(args.run, args.members)
    print(f"ensemble of {', '.join(read_manifest(out)['members'])} in {out}")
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
    unfinished = [t for t in result["trials"] if t["kept"] is None]
    if unfinished:  # interrupted, or a trial failed: never "success" (Ray keeps each error)
        print(f"uavdqn: error: {len(unfinished)} of {len(result['trials'])} trials did not "
              f"finish (interrupted or failed; errors in {Path(args.out) / 'tune'}); "
              f"`uavdqn sweep --out {args.out} --resume` continues them", file=sys.stderr)
        return 2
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
