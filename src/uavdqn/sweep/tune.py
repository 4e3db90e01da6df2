"""``uavdqn sweep``: every (setting, seed) pair of a grid is a Ray Tune trial that runs the
ordinary trainer into an ordinary run folder, so ``evaluate``, ``report`` and ``fly`` work on
each trial.

Layout of ``DIR``: ``trials/<setting>-seed<S>/`` (run folders), ``sweep.yaml`` (what was
asked, so ``--resume`` repeats it), ``sweep.json`` (each trial's run folder, seed, overrides
and the judged metrics of its kept and final agents, and per setting and metric the mean,
IQM and 95% stratified bootstrap interval, :mod:`uavdqn.sweep.stats`), ``results.md`` (the
same table as Markdown) and Ray Tune's own records under ``tune/``.

Trials are idempotent, which is how a sweep resumes: a trial whose run folder has finished
(``summary.json``, not interrupted) only reports its results; one with a checkpoint continues
from it (``--resume`` of the trainer); any other starts afresh. A local Ray instance is the
default (started and stopped here; on 2 cores, 2 trials at once with ``--cpus-per-trial 1``);
``--address`` sends the trials to a cluster, whose workers must reach ``DIR`` (a shared file
system). Ray is an optional extra: ``pip install -e ".[sweep]"``.
"""

from __future__ import annotations

import itertools
import json
import math
import signal
import socket
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from uavdqn.dqn.config import TrainConfig, parse_key_values
from uavdqn.errors import ClusterUnreachableError, MissingExtraError
from uavdqn.fileio import atomic_write_text
from uavdqn.sweep.stats import summarise_runs

METRICS = ("success_rate", "failure_rate", "spl")


@dataclass
class SweepSpec:
    """What a sweep runs: a config, seeds, a grid and fixed overrides."""

    config: str
    seeds: list[int]
    grid: dict[str, list[Any]] = field(default_factory=dict)
    overrides: list[str] = field(default_factory=list)
    cpus_per_trial: int = 1
    judged_episodes: int = 100

    def settings(self) -> list[dict[str, Any]]:
        """Every combination of the grid's values (one empty setting without a grid)."""
        keys = sorted(self.grid)
        return [dict(zip(keys, values)) for values in
                itertools.product(*(self.grid[k] for k in keys))] or [{}]

    def trials(self) -> list[dict[str, Any]]:
        """(setting, seed) pairs with their names, run folders' names and full overrides."""
        out = []
        for setting in self.settings():
            label = ",".join(f"{k}={_text(v)}" for k, v in setting.items()) or "base"
            for seed in self.seeds:
                overrides = [*self.overrides, *(f"{k}={_text(v)}" for k, v in setting.items()),
                             f"seed={seed}", f"threads={self.cpus_per_trial}"]
                out.append({"setting": label, "seed": seed, "overrides": overrides,
                            "name": f"{_slug(label)}-seed{seed}"})
        return out

    def check(self) -> None:
        """Build every trial's config now, so a bad grid value is refused before Ray starts."""
        if not self.seeds:
            raise ValueError("--seeds needs at least one seed, e.g. --seeds 0,1,2")
        if any(s < 0 for s in self.seeds):
            raise ValueError(f"--seeds must be 0 or more, got {self.seeds}")
        if self.cpus_per_trial < 1:
            raise ValueError(f"--cpus-per-trial must be at least 1, got {self.cpus_per_trial}")
        for trial in self.trials():
            TrainConfig.load(self.config, trial["overrides"])


def parse_grid(items: list[str]) -> dict[str, list[Any]]:
    """``key=v1,v2`` items as ``{key: [v1, v2]}`` (each value parsed as YAML)."""
    grid: dict[str, list[Any]] = {}
    for item in items:
        key, sep, values = item.partition("=")
        if not sep or not key or not values:
            raise ValueError(f"--grid {item!r} must look like key=v1,v2")
        key = key.strip()
        if key in grid:
            raise ValueError(f"--grid {key} is given twice; list all its values in one "
                             f"--grid {key}=v1,v2")
        grid[key] = [parse_key_values([f"{key}={v}"], "--grid")[key] for v in values.split(",")]
        same = [v for i, v in enumerate(grid[key]) if v in grid[key][:i]]
        if same:
            raise ValueError(f"--grid {item!r}: the value {same[0]!r} comes twice (YAML reads "
                             "on, true and yes alike); give each value once")
    return grid


def run_sweep(spec: SweepSpec, out: Path, address: str | None = None, resume: bool = False,
              log=print) -> dict[str, Any]:
    """Run (or resume) the sweep into ``out``; returns what ``sweep.json`` holds."""
    try:
        import ray
        import ray.tune  # the extra is there, checked before anything runs
    except ImportError:
        raise MissingExtraError("uavdqn sweep needs Ray Tune: pip install -e \".[sweep]\"") \
            from None
    out = Path(out).resolve()
    saved = out / "sweep.yaml"
    if resume:
        if not saved.is_file():
            raise FileNotFoundError(f"{out} has no sweep.yaml to resume: is it a sweep folder?")
        spec = SweepSpec(**yaml.safe_load(saved.read_text()))
    elif saved.is_file():
        raise FileExistsError(f"{out} already holds a sweep; pass --resume to continue it or "
                              "choose another --out")
    spec.check()
    own_ray = not ray.is_initialized()
    if own_ray:  # before anything is written: a dead cluster leaves no half-made sweep
        if address not in (None, "auto", "local"):
            check_cluster(address)
        try:
            ray.init(address=address, include_dashboard=False, log_to_driver=False,
                     configure_logging=False)
        except ConnectionError as err:
            raise ClusterUnreachableError(
                f"no Ray cluster at --address {address}: {str(err).splitlines()[0]}; start "
                "one with ray start --head, or leave out --address for a local Ray") from None
    started = time.perf_counter()
    try:
        with terminate_as_interrupt():
            _fit(spec, out, saved)
    finally:
        if own_ray:
            ray.shutdown()
    return write_results(out, spec.trials(), time.perf_counter() - started, log)


def _fit(spec: SweepSpec, out: Path, saved: Path) -> None:
    """Record what was asked (``sweep.yaml``) and run every trial under Ray Tune."""
    from ray import tune

    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(saved, yaml.safe_dump(spec.__dict__, sort_keys=False))
    trainable = tune.with_resources(_trial, {"cpu": spec.cpus_per_trial})
    tuner = tune.Tuner(
        trainable,
        param_space={"trial": tune.grid_search(spec.trials()), "config": spec.config,
                     "out": str(out), "judged_episodes": spec.judged_episodes},
        run_config=tune.RunConfig(name="tune", storage_path=str(out), verbose=1,
                                  progress_reporter=tune.CLIReporter(
                                      metric_columns=["step", "success_rate"],
                                      parameter_columns={"trial/name": "trial"},
                                      max_report_frequency=30)))
    tuner.fit()


@contextmanager
def terminate_as_interrupt():
    """SIGTERM (``kill``) stops the sweep as Ctrl-C does (it is turned into SIGINT, which Ray
    Tune handles by saving its state), so the local Ray's helper processes are shut down
    rather than orphaned. (``kill -9`` cannot be caught: ``ray stop`` ends what is left.)"""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        signal.raise_signal(signal.SIGINT)

    old = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def check_cluster(address: str, timeout: float = 5.0) -> None:
    """Refuse in one line a ``HOST:PORT`` where nothing answers (Ray itself retries for
    minutes and then blames authentication); ``ray://`` client addresses are probed too."""
    hostport = address.split("://", 1)[-1]
    host, sep, port = hostport.rpartition(":")
    if not sep or not port.isdigit() or not host:
        raise ClusterUnreachableError(f"--address must be auto or HOST:PORT, got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as err:
        reason = err.strerror or type(err).__name__
        raise ClusterUnreachableError(
            f"no Ray cluster answers at --address {address} ({reason}): start one there with "
            f"ray start --head --port {port}, or leave out --address for a local Ray") from None


def _trial(params: dict[str, Any]) -> None:
    """One Ray Tune trial: train (or continue, or skip when finished), report each
    evaluation, then judge the kept and the final agents."""
    from ray import tune

    from uavdqn.dqn.rundir import has_checkpoint
    from uavdqn.dqn.trainer import train

    trial = params["trial"]
    run_dir = Path(params["out"]) / "trials" / trial["name"]
    cfg = TrainConfig.load(params["config"], trial["overrides"])
    if not _finished(run_dir):
        def report(step: int, result) -> None:
            tune.report({"step": step, "success_rate": result.success_rate})

        train(cfg, run_dir, resume=has_checkpoint(run_dir), progress=False, on_eval=report)
    judged = _judged(run_dir, params["judged_episodes"])
    tune.report({"step": judged["global_step"], "success_rate": judged["kept"]["success_rate"],
                 "done": True})


def _finished(run_dir: Path) -> bool:
    summary = run_dir / "summary.json"
    if not summary.is_file():
        return False
    return not json.loads(summary.read_text()).get("interrupted", True)


def _judged(run_dir: Path, episodes: int) -> dict[str, Any]:
    """The kept and the final agents of a finished trial on the judged episodes (cached in
    the run folder as ``judged.json``)."""
    from uavdqn.dqn.checkpoint import read_state, resolve_checkpoint
    from uavdqn.dqn.loading import greedy_policy, judged_env_kwargs, kept_agent, load_agent
    from uavdqn.evaluation.metrics import evaluate
    from uavdqn.evaluation.seeds import JUDGED_SEED

    cache = run_dir / "judged.json"
    if cache.is_file():
        return json.loads(cache.read_text())
    out: dict[str, Any] = {"global_step": int(read_state(resolve_checkpoint(run_dir))
                                              ["global_step"])}
    for role, path in (("kept", kept_agent(str(run_dir))), ("final", str(run_dir))):
        agent, cfg, ckpt = load_agent(path)
        result = evaluate(greedy_policy(agent), cfg.env_id, episodes, 4, seed=JUDGED_SEED,
                          frame_stack=cfg.frame_stack, env_kwargs=judged_env_kwargs(cfg))
        out[role] = {"checkpoint": ckpt.name, **{k: getattr(result, k) for k in METRICS}}
    atomic_write_text(cache, json.dumps(out, indent=1))
    return out


def write_results(out: Path, trials: list[dict[str, Any]], wall: float, log=print
                  ) -> dict[str, Any]:
    """``sweep.json`` and ``results.md`` from the trials' judged results."""
    rows, by_setting = [], {}
    for trial in trials:
        run_dir = out / "trials" / trial["name"]
        judged = json.loads((run_dir / "judged.json").read_text()) \
            if (run_dir / "judged.json").is_file() else None
        rows.append({"run_dir": str(run_dir), "setting": trial["setting"], "seed": trial["seed"],
                     "overrides": trial["overrides"],
                     "global_step": judged["global_step"] if judged else None,
                     "kept": judged["kept"] if judged else None,
                     "final": judged["final"] if judged else None})
        if judged is not None:
            by_setting.setdefault(trial["setting"], []).append(judged)
    aggregate = {
        setting: {f"{role}_{m}": summarise_runs([j[role][m] for j in found])
                  for role in ("kept", "final") for m in METRICS}
        for setting, found in by_setting.items()}
    result = {"trials": rows, "aggregate": aggregate, "wall_time_s": round(wall, 1)}
    atomic_write_text(out / "sweep.json", json.dumps(_nulls(result), indent=1))
    atomic_write_text(out / "results.md", markdown_table(aggregate))
    log(markdown_table(aggregate))
    log(f"wrote {out / 'sweep.json'} and {out / 'results.md'} ({wall / 60:.1f} min)")
    return result


def markdown_table(aggregate: dict[str, Any]) -> str:
    """One row per setting: IQM [95% CI] of each judged metric, kept and final agents."""
    cols = [f"{role}_{m}" for role in ("kept", "final") for m in METRICS]
    lines = ["| setting | runs | " + " | ".join(cols) + " |",
             "| --- | --- | " + " | ".join("---" for _ in cols) + " |"]
    for setting, stats in aggregate.items():
        cells = []
        for c in cols:
            s = stats[c]
            low, high = s["ci95"]
            cells.append(f"{s['iqm']:.3f} [{low:.3f}, {high:.3f}]")
        lines.append(f"| {setting} | {stats[cols[0]]['n']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _nulls(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _nulls(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_nulls(v) for v in value]
    return value


def _text(value: Any) -> str:
    return str(value).lower() if isinstance(value, bool) else str(value)


def _slug(label: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in label)
