"""Choosing the kept agent: a second, larger evaluation of the best few candidates.

A run evaluates its greedy agent every ``eval_interval`` steps on ``eval_episodes`` episodes,
and ``checkpoints/best`` keeps the agent of the best evaluation. The best of 30 evaluations of
50 episodes flatters its winner: an agent that succeeds 85% of the time reads 94% on one of
them often enough, and the winner's next 100 episodes bring it back down. So, when the config
sets ``select_top`` > 0, the trainer also keeps the agents of the ``select_top`` best
evaluations as ``checkpoints/candidate-NNNNNNNNN`` (:func:`keep_candidate`) and, at the end of
the run, :func:`select` evaluates each of them (and each periodic checkpoint) again on
``select_episodes`` fresh episodes and copies the winner of that second evaluation to
``checkpoints/selected``.

The second evaluation's episodes are seeded from
:data:`~uavdqn.evaluation.seeds.SELECTION_SEED`, on 4 envs like ``uavdqn evaluate``: apart
from the in-training evaluations and from the episodes results are judged on
(:mod:`uavdqn.evaluation.seeds`), so the figure that is published was not selected on.
The periodic checkpoints (``checkpoint_interval``, and the final agent) are candidates too.
``uavdqn select RUN`` runs the same selection on a finished run; a run trained without
``select_top`` offers its periodic checkpoints and ``best``. Its ``--set KEY=VALUE`` flies the
selection's episodes under other env options than the run's own (``env_options``: for
example with the flight controller's collision prevention under the agents, as they are
judged), recorded in ``selection.json``.

With an ensemble size K (``select_ensemble``, ``uavdqn select --ensemble``) the K best agents
of the second evaluation also become one agent flying their mean Q-values
(:mod:`uavdqn.dqn.ensemble`), which flies the same episodes; ``selection.json`` records its
result and names the kept agent: the ensemble if it did better than the winner, else
``checkpoints/selected``. The choice uses the selection's episodes only.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavdqn.dqn.checkpoint import CheckpointError, CheckpointWriter, read_state
from uavdqn.dqn.ensemble import write_ensemble
from uavdqn.dqn.loading import greedy_policy, judged_env_kwargs, load_agent, load_ensemble
from uavdqn.dqn.pilot import check_overrides
from uavdqn.evaluation.metrics import EvalResult, best_first, evaluate, rank_key
from uavdqn.evaluation.seeds import SELECTION_SEED
from uavdqn.fileio import atomic_write_text, replace_dir, staging_dir, stand_in

CANDIDATE_PREFIX = "candidate-"
_ROW_FIELDS = ("success_rate", "failure_rate", "timeout_rate", "mean_steps", "path_ratio",
               "spl")


def candidates(run_dir: str | Path) -> list[Path]:
    """The checkpoints a run's agent is selected from, in step order: every checkpoint the run
    saved (the periodic ``step-*`` ones, which include the final agent, and the
    ``candidate-*`` ones it kept with ``select_top``; ``best`` when it kept no candidates,
    since ``best`` is then the only evaluated agent that may be missing). Two checkpoints of
    the same step hold the same agent: only the first is listed."""
    root = Path(run_dir) / "checkpoints"
    if not root.is_dir():
        raise CheckpointError(f"{run_dir} has no checkpoints folder: is it a run folder?")
    complete = [p for p in sorted(root.iterdir()) if (p / "state.json").exists()]
    found = [p for p in complete if p.name.startswith(("step-", CANDIDATE_PREFIX))]
    if not any(p.name.startswith(CANDIDATE_PREFIX) for p in found):
        found += [p for p in complete if p.name == "best"]
    by_step: dict[int, Path] = {}
    for p in found:
        by_step.setdefault(int(read_state(p)["global_step"]), p)
    if not by_step:
        raise CheckpointError(f"{run_dir} holds no complete checkpoint to select from")
    return [by_step[k] for k in sorted(by_step)]


def keep_candidate(writer: CheckpointWriter, counters: dict[str, Any], result: EvalResult,
                   top: int) -> Path | None:
    """Keep the agent just evaluated (``result``) as a candidate if it is among the ``top``
    best evaluations so far, and drop the candidate it pushes out. Returns the folder written,
    or None when the agent did not make the cut."""
    root = writer.run_dir / "checkpoints"
    kept = []
    if root.is_dir():
        for p in root.iterdir():
            if p.name.startswith(CANDIDATE_PREFIX) and (p / "state.json").exists():
                first = read_state(p)["eval"]
                kept.append((rank_key(first["success_rate"], first["failure_rate"]), p))
    kept.sort(key=lambda item: item[0], reverse=True)  # stable: earlier wins a tie
    key = rank_key(result.success_rate, result.failure_rate)
    if len(kept) >= top and key <= kept[top - 1][0]:
        return None
    name = f"{CANDIDATE_PREFIX}{int(counters['global_step']):09d}"
    path = writer.save(counters, name=name, extra={"eval": result.to_dict()})
    for _, old in kept[top - 1:]:
        if old != path:
            shutil.rmtree(old, ignore_errors=True)
    return path


@dataclass
class Selection:
    """What :func:`select` found: every candidate's second evaluation and the winner."""

    episodes: int
    seed: int
    rows: list[dict[str, Any]]
    winner: str
    path: Path
    env_options: dict[str, Any] = field(default_factory=dict)
    """Env options flown on top of the run's own (``select(env_options=...)``)."""
    ensemble: dict[str, Any] | None = None
    """The ensemble's members and its evaluation on the same episodes, when one was built."""
    kept: Path | None = None
    """The agent to judge: the ensemble when it did better than the winner, else
    ``checkpoints/selected`` (set by :func:`select`)."""

    def __post_init__(self) -> None:
        if self.kept is None:
            self.kept = self.path

    @property
    def winner_row(self) -> dict[str, Any]:
        """The winner's row of :attr:`rows`."""
        return next(r for r in self.rows if r["checkpoint"] == self.winner)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (as written to ``selection.json``)."""
        return {"episodes": self.episodes, "seed": self.seed,
                "env_options": self.env_options, "winner": self.winner, "rows": self.rows,
                "ensemble": self.ensemble, "kept": self.kept.name}


def select(run_dir: str | Path, episodes: int, seed: int = SELECTION_SEED, num_envs: int = 4,
           log=None, ensemble: int = 0, env_options: dict[str, Any] | None = None
           ) -> Selection:
    """Evaluate every candidate of a run greedily on ``episodes`` fresh episodes and copy the
    best (highest success rate, then fewest collisions, then the earlier) to
    ``checkpoints/selected``; the table goes to ``selection.json`` in the run folder. With
    ``ensemble`` > 0 the best ``ensemble`` agents also become ``checkpoints/ensemble``
    (:func:`uavdqn.dqn.ensemble.write_ensemble`), which flies the same episodes;
    :attr:`Selection.kept` is then the ensemble if it did better than the winner there.
    ``env_options`` are env options the episodes fly with on top of the run's judged ones
    (:func:`~uavdqn.dqn.loading.judged_env_kwargs`); one that changes what the agents'
    networks read is refused (:func:`~uavdqn.dqn.pilot.check_overrides`).

    ``log`` (a ``print``-like function) is told each candidate's result as it comes.
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"the selection needs at least 1 episode per candidate, got "
                         f"{episodes!r}")
    if isinstance(ensemble, bool) or not isinstance(ensemble, int) or ensemble < 0:
        raise ValueError(f"an ensemble size must be a whole number >= 0, got {ensemble!r}")
    run_dir = Path(run_dir)
    env_options = dict(env_options or {})

    def fly(agent, cfg) -> EvalResult:
        """The agent on the selection's episodes (the same for every agent)."""
        check_overrides(cfg, env_options)  # refused before anything is written
        return evaluate(greedy_policy(agent), cfg.env_id, episodes, num_envs, seed=seed,
                        frame_stack=cfg.frame_stack,
                        env_kwargs={**judged_env_kwargs(cfg), **env_options})

    rows: list[dict[str, Any]] = []
    for ckpt in candidates(run_dir):
        result = fly(*load_agent(ckpt)[:2])
        state = read_state(ckpt)
        rows.append({"checkpoint": ckpt.name, "global_step": int(state["global_step"]),
                     "first_eval": ({k: state["eval"][k] for k in
                                     ("episodes", "success_rate", "failure_rate")}
                                    if "eval" in state else None),
                     **{k: getattr(result, k) for k in _ROW_FIELDS}})
        if log is not None:
            log(f"  {ckpt.name:<22} step {rows[-1]['global_step']:>9,}  success "
                f"{result.success_rate:6.1%}  failure {result.failure_rate:6.1%}  timeout "
                f"{result.timeout_rate:6.1%}")
    root = run_dir / "checkpoints"
    winner = root / best_first(rows)[0]["checkpoint"]
    selection = Selection(episodes, seed, rows, winner.name, root / "selected", env_options)
    with stand_in(root / "selected"):
        tmp = staging_dir(root, ".selected.")
        try:
            shutil.copytree(winner, tmp / "selected")
            state = read_state(tmp / "selected")
            state["selection"] = {"from": winner.name, "episodes": episodes, "seed": seed,
                                  "env_options": env_options, **selection.winner_row}
            (tmp / "selected" / "state.json").write_text(json.dumps(state, indent=1))
            replace_dir(tmp / "selected", root / "selected")
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    if ensemble:
        agent, cfg, path = load_ensemble(write_ensemble(run_dir, ensemble,
                                                        selection.to_dict()))
        result = fly(agent, cfg)
        selection.ensemble = {"members": agent.names,
                              **{k: getattr(result, k) for k in _ROW_FIELDS}}
        if log is not None:
            log(f"  {'ensemble':<22} {len(agent.names)} best above  success "
                f"{result.success_rate:6.1%}  failure {result.failure_rate:6.1%}  timeout "
                f"{result.timeout_rate:6.1%}")
        # the ensemble is kept only when it does better than the winner on the same episodes
        if rank_key(result.success_rate, result.failure_rate) > \
                rank_key(selection.winner_row["success_rate"],
                         selection.winner_row["failure_rate"]):
            selection.kept = path
    atomic_write_text(run_dir / "selection.json", json.dumps(selection.to_dict(), indent=1))
    return selection
