"""The kept agent as an ensemble: the mean Q-values of a run's K best selected agents.

Late in a DQN run on the paper task the greedy policy still changes from one evaluation to the
next, and two good agents of one run tend to fail at different places (one by flying forward
into a wall, another by a sidestep). Flying the mean of their Q-values keeps the actions they
agree on and lets the others outvote one agent's mistake: a checkpoint ensemble (as in
snapshot ensembles, Huang et al. 2017), which costs K forward passes per step and no training.

:func:`write_ensemble` ranks the rows of a run's ``selection.json`` (:mod:`uavdqn.dqn.selection`,
200 episodes per agent from seed 30,000) with the same ranking as every other choice of agent
(:func:`uavdqn.evaluation.metrics.best_first`, a tie keeps the earlier agent), copies the K best
agents' weights and states into ``checkpoints/ensemble/members/`` and writes
``checkpoints/ensemble/ensemble.json``. The folder is complete on its own (a later selection
may drop the candidates it came from) and is written to a temporary folder first, then
renamed. :func:`uavdqn.dqn.loading.load_ensemble` reads it back; ``uavdqn evaluate`` and
``uavdqn fly`` accept it like any checkpoint folder.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from uavdqn.dqn.checkpoint import CheckpointError
from uavdqn.evaluation.metrics import best_first
from uavdqn.fileio import replace_dir, staging_dir, stand_in

FORMAT = "uavdqn.ensemble/1"
MANIFEST = "ensemble.json"
#: Files of a member checkpoint the ensemble needs (the optimizer state is left behind).
MEMBER_FILES = ("state.json", "model.safetensors")


class EnsembleAgent:
    """Several trained agents of one config acting as one: greedy on their mean Q-values."""

    def __init__(self, members: list, names: list[str]) -> None:
        if not members:
            raise ValueError("an ensemble needs at least one member")
        self.members = members
        self.names = names
        self.config = members[0].config
        self.n_actions = members[0].n_actions
        self.goal_dim = members[0].goal_dim

    def q_values(self, frames: np.ndarray, goal: np.ndarray | None = None) -> np.ndarray:
        """Mean of the members' Q-values (N, A) for a batch of stacks."""
        return np.mean([m.q_values(frames, goal) for m in self.members], axis=0)


def is_ensemble(path: str | Path) -> bool:
    """Whether ``path`` is an ensemble folder (it holds ``ensemble.json``)."""
    return (Path(path) / MANIFEST).is_file()


def write_ensemble(run_dir: str | Path, k: int, selection: dict[str, Any] | None = None
                   ) -> Path:
    """Build ``checkpoints/ensemble`` from the ``k`` best rows of a selection (fewer when
    fewer agents were selected from): ``selection`` as :func:`uavdqn.dqn.selection.select`
    has it, or else the run's ``selection.json``. Returns the folder."""
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise ValueError(f"an ensemble needs at least 1 member, got {k!r}")
    run_dir = Path(run_dir)
    root = run_dir / "checkpoints"
    if selection is None:
        sel_file = run_dir / "selection.json"
        if not sel_file.is_file():
            raise CheckpointError(f"{run_dir} has no selection.json: run `uavdqn select "
                                  f"{run_dir}` first")
        selection = json.loads(sel_file.read_text())
    top = best_first(selection["rows"])[:k]
    with stand_in(root / "ensemble"):
        tmp = staging_dir(root, ".ensemble.")
        try:
            out = tmp / "ensemble"
            for row in top:
                src = root / row["checkpoint"]
                dst = out / "members" / row["checkpoint"]
                dst.mkdir(parents=True)
                for name in MEMBER_FILES:
                    if not (src / name).is_file():
                        raise CheckpointError(f"{src / name} is missing: the selected agent's "
                                              "checkpoint is gone; run `uavdqn select` again")
                    shutil.copy2(src / name, dst / name)
            manifest = {"format": FORMAT, "members": [r["checkpoint"] for r in top],
                        "selection": {"episodes": selection["episodes"], "seed": selection["seed"],
                                      "rows": top}}
            (out / MANIFEST).write_text(json.dumps(manifest, indent=1))
            replace_dir(out, root / "ensemble")
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    return root / "ensemble"


def read_manifest(path: str | Path) -> dict[str, Any]:
    """An ensemble folder's ``ensemble.json``, checked for its format and its members."""
    path = Path(path)
    try:
        manifest = json.loads((path / MANIFEST).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"{path / MANIFEST}: unreadable ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise CheckpointError(f"{path / MANIFEST}: not a {FORMAT} manifest")
    members = manifest.get("members")
    if not isinstance(members, list) or not members or not all(
            isinstance(m, str) and "/" not in m and m not in ("", ".", "..") for m in members):
        raise CheckpointError(f"{path / MANIFEST}: 'members' must be a non-empty list of "
                              "checkpoint names")
    return manifest
