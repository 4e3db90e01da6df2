"""Benchmark suites: load one, hash it, fly a policy on every task, tabulate the results."""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from importlib import resources
from typing import Any, Protocol

import yaml

from uavdqn.evaluation.metrics import EnvPolicy, Policy, evaluate

#: The suites shipped with the package.
SUITES = ("v1", "smoke")
#: The result fields of each task, and of the mean row.
FIELDS = ("success_rate", "failure_rate", "timeout_rate", "spl", "mean_steps")


@dataclass(frozen=True)
class Task:
    """One task of a suite: ``episodes`` episodes of ``env_id`` with ``options``, seeds from
    ``seed`` on."""

    name: str
    env_id: str
    episodes: int
    seed: int
    options: dict[str, Any]


@dataclass(frozen=True)
class Suite:
    """A named list of tasks, frozen by :attr:`hash`."""

    name: str
    tasks: tuple[Task, ...]
    hash: str


class BenchPolicy(Protocol):
    """What :func:`run_suite` flies: for each task, the policy, its env options and frame
    stack (:mod:`uavdqn.bench.policies` makes one from a ``POLICY`` argument)."""

    label: str

    def for_task(self, task: Task) -> tuple[Policy | EnvPolicy, dict[str, Any], int]:
        """(policy, env options, frame stack) for ``task``."""
        ...


def load_suite(name: str) -> Suite:
    """A shipped suite by name (:data:`SUITES`)."""
    if name not in SUITES:
        raise ValueError(f"unknown suite {name!r}; the shipped suites are {list(SUITES)}")
    text = (resources.files("uavdqn.bench") / "suites" / f"{name}.yaml").read_text()
    data = yaml.safe_load(text)
    tasks = tuple(Task(name=k, env_id=v["env_id"], episodes=int(v["episodes"]),
                       seed=int(v["seed"]), options=dict(v.get("options", {})))
                  for k, v in data["tasks"].items())
    canonical = json.dumps({"name": data["name"], "tasks": {
        t.name: {"env_id": t.env_id, "episodes": t.episodes, "seed": t.seed,
                 "options": t.options} for t in tasks}}, sort_keys=True)
    return Suite(name=data["name"], tasks=tasks,
                 hash=hashlib.sha256(canonical.encode()).hexdigest()[:16])


def run_suite(suite: Suite, policy: BenchPolicy, num_envs: int = 4,
              tasks: list[str] | None = None, log=None) -> dict[str, Any]:
    """Fly ``policy`` on the suite's tasks (all, or those named in ``tasks``); returns the
    result: ``{"suite", "suite_hash", "policy", "tasks": {NAME: {...}}, "mean": {...}}``."""
    chosen = [t for t in suite.tasks if tasks is None or t.name in tasks]
    unknown = sorted(set(tasks or []) - {t.name for t in suite.tasks})
    if unknown:
        raise ValueError(f"suite {suite.name} has no task(s) {unknown}; its tasks are "
                         f"{[t.name for t in suite.tasks]}")
    results: dict[str, dict[str, Any]] = {}
    for task in chosen:
        act, kwargs, stack = policy.for_task(task)
        r = evaluate(act, task.env_id, task.episodes, num_envs, seed=task.seed,
                     frame_stack=stack, env_kwargs=kwargs)
        results[task.name] = {"episodes": r.episodes, "success_rate": r.success_rate,
                              "failure_rate": r.failure_rate, "timeout_rate": r.timeout_rate,
                              "spl": None if math.isnan(r.spl) else r.spl,
                              "mean_steps": r.mean_steps}
        if log:
            log(f"  {task.name}: success {r.success_rate:.0%}, SPL {r.spl:.3f}")
    mean = {f: _mean([v[f] for v in results.values()]) for f in FIELDS}
    return {"suite": suite.name, "suite_hash": suite.hash, "policy": policy.label,
            "tasks": results, "mean": mean}


def _mean(values: list) -> float | None:
    vals = [v for v in values if v is not None]
    return sum(vals) / len(vals) if vals else None


def markdown_table(result: dict[str, Any]) -> str:
    """The result as a Markdown table, one row per task and a mean row."""
    def pct(v):
        return "n/a" if v is None else f"{100 * v:.0f}%"

    def num(v):
        return "n/a" if v is None else f"{v:.3f}"

    rows = [f"`uavdqn bench` suite {result['suite']} ({result['suite_hash']}), policy "
            f"`{result['policy']}`", "",
            "| task | success | collisions | timeouts | SPL |", "| --- | --- | --- | --- | --- |"]
    for name, r in [*result["tasks"].items(), ("mean", result["mean"])]:
        rows.append(f"| {name} | {pct(r['success_rate'])} | {pct(r['failure_rate'])} | "
                    f"{pct(r['timeout_rate'])} | {num(r['spl'])} |")
    return "\n".join(rows) + "\n"
