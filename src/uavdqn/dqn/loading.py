"""Trained agents back from disk, and the greedy policies that fly them.

:func:`load_agent` takes a run folder (its latest checkpoint), a checkpoint folder or an
ensemble folder (:mod:`uavdqn.dqn.ensemble`) and returns a ready agent with its config. The
network's shape (actions, frame size, goal size) is read from the checkpoint; checkpoints
written before it recorded them are measured on their env instead. :func:`greedy_policy` turns
an agent into a policy for :func:`uavdqn.evaluation.metrics.evaluate`.
"""

from __future__ import annotations

import json
from dataclasses import replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from uavdqn.dqn.agent import DQNAgent
from uavdqn.dqn.checkpoint import CheckpointError, load_weights, read_state, resolve_checkpoint
from uavdqn.dqn.config import TrainConfig
from uavdqn.dqn.ensemble import MANIFEST, EnsembleAgent, is_ensemble, read_manifest
from uavdqn.fileio import recover_dir


def network_shape(state: dict[str, Any], cfg: TrainConfig) -> dict[str, Any]:
    """``{"n_actions", "frame", "goal_dim"}`` (and ``"pad"`` where recorded; agents that
    predate it read their frames unpadded) of a checkpoint's network: as recorded, or (for
    checkpoints that predate the record) measured on the env it was trained on."""
    shape = state.get("network")
    if isinstance(shape, dict):
        return shape
    import gymnasium as gym

    from uavdqn.envs import register_envs

    register_envs()
    env = gym.make(cfg.env_id, **cfg.env_kwargs)
    space, n = env.observation_space, int(env.action_space.n)
    env.close()
    image = space["image"] if isinstance(space, gym.spaces.Dict) else space
    goal_dim = int(space["goal"].shape[0]) if isinstance(space, gym.spaces.Dict) else 0
    return {"n_actions": n, "frame": list(image.shape[:2]), "goal_dim": goal_dim}


#: How a pretrained agent shipped in the package is named wherever a run or checkpoint is.
PRETRAINED_PREFIX = "pretrained:"


def pretrained_names() -> list[str]:
    """The agents shipped in ``uavdqn/pretrained`` (``pretrained:NAME``)."""
    root = resources.files("uavdqn") / "pretrained"
    if not root.is_dir():
        return []
    return sorted(p.name for p in root.iterdir()
                  if p.is_dir() and ((p / "state.json").is_file() or (p / MANIFEST).is_file()))


def resolve_pretrained(name: str) -> Path:
    """The folder of the shipped agent ``pretrained:NAME`` (or ``NAME``)."""
    name = name.removeprefix(PRETRAINED_PREFIX)
    if name not in pretrained_names():
        raise CheckpointError(f"no pretrained agent {name!r}; shipped agents are "
                              f"{[PRETRAINED_PREFIX + n for n in pretrained_names()]}")
    with resources.as_file(resources.files("uavdqn") / "pretrained" / name) as folder:
        return Path(folder)


def load_agent(path: str | Path, device: str = "cpu"
               ) -> tuple[DQNAgent | EnsembleAgent, TrainConfig, Path]:
    """The trained agent of a run folder (latest checkpoint), a checkpoint folder, an
    ensemble folder, or a shipped agent (``pretrained:paper``, ``pretrained:random-city``).

    Returns (agent, its config, the checkpoint folder). Refuses, with
    :class:`~uavdqn.dqn.checkpoint.CheckpointError`, anything that is not a valid checkpoint.

    Example:
        >>> import uavdqn
        >>> agent, cfg, folder = uavdqn.load_agent("pretrained:random-city")  # doctest: +SKIP
    """
    if str(path).startswith(PRETRAINED_PREFIX):  # the shipped folder, with what it flies with
        folder = resolve_pretrained(str(path))
        agent, cfg, ckpt = load_agent(folder, device)
        return agent, judged_with(cfg, shipped_options(folder)), ckpt
    if is_ensemble(path):
        return load_ensemble(path, device)
    ckpt = resolve_checkpoint(path)
    state = read_state(ckpt)
    cfg = TrainConfig.from_dict(state["config"], where=str(ckpt / "state.json"))
    shape = network_shape(state, cfg)
    agent = DQNAgent(cfg, int(shape["n_actions"]), tuple(shape["frame"]),
                     int(shape["goal_dim"]), device, pad=tuple(shape.get("pad", (0, 0, 0, 0))))
    load_weights(agent, ckpt, optimizer=False)
    return agent, cfg, ckpt


def shipped_options(folder: str | Path) -> dict[str, Any]:
    """The env options a shipped agent flies with (``flies_with`` in its ``pretrained.json``,
    for instance ``{"collision_prevention": 1.5, "goal_horizon": 250}``); {} when none."""
    record = Path(folder) / "pretrained.json"
    if not record.is_file():
        return {}
    try:
        options = json.loads(record.read_text()).get("flies_with", {})
    except (OSError, ValueError, AttributeError) as exc:
        raise CheckpointError(f"{record} is not a readable record ({exc}); reinstall "
                              "uavdqn") from None
    if not isinstance(options, dict):
        raise CheckpointError(f"{record}: 'flies_with' must map env options to values; "
                              "reinstall uavdqn")
    return options


def judged_with(cfg: TrainConfig, options: dict[str, Any]) -> TrainConfig:
    """``cfg`` judged with ``options`` added to its evaluation envs' options (so every face
    that flies it, the pilot, ``evaluate`` and ``fly``, uses them unless told otherwise)."""
    if not options:
        return cfg
    return replace(cfg, eval_env_kwargs={**cfg.eval_env_kwargs, **options})


def load_ensemble(path: str | Path, device: str = "cpu"
                  ) -> tuple[EnsembleAgent, TrainConfig, Path]:
    """(the ensemble agent, its config, the folder) of an ensemble folder. Members must share
    one env and observation layout; anything else is refused with
    :class:`~uavdqn.dqn.checkpoint.CheckpointError`."""
    path = Path(path)
    names = read_manifest(path)["members"]
    agents, configs = [], []
    for name in names:
        agent, cfg, _ = load_agent(path / "members" / name, device)
        agents.append(agent)
        configs.append(cfg)
    layout = {(c.env_id, c.frame_stack, json.dumps(c.env_kwargs, sort_keys=True))
              for c in configs}
    if len(layout) > 1:
        raise CheckpointError(f"{path}: the members were trained on different envs or frames")
    return EnsembleAgent(agents, names), configs[0], path


def kept_agent(path: str) -> str:
    """What ``evaluate RUN`` judges: a run's kept agent (named in its ``selection.json``) when
    it has one, else what was given (a checkpoint, an ensemble, a run's latest checkpoint, a
    pretrained name).

    Raises:
        CheckpointError: a ``selection.json`` that is not a selection table, that names a
            folder outside the run's ``checkpoints``, or one that is missing (a selection
            killed while it swapped folders): never a silent fall-back to another agent.
    """
    sel = Path(path) / "selection.json"
    if not sel.is_file():
        return path
    again = f"run `uavdqn select {path}` to choose the kept agent again"
    try:
        table = json.loads(sel.read_text())
    except (OSError, ValueError) as exc:
        raise CheckpointError(f"{sel} is not readable JSON ({exc}); {again}") from None
    if not isinstance(table, dict):
        raise CheckpointError(f"{sel} is not a selection table (a JSON object); {again}")
    if "kept" not in table:  # written before selections named their kept agent
        return path
    kept = table["kept"]
    if not isinstance(kept, str) or kept in ("", ".", "..") or Path(kept).name != kept:
        raise CheckpointError(f"{sel}: 'kept' must name a folder in {Path(path) / 'checkpoints'}"
                              f", got {kept!r}; {again}")
    folder = Path(path) / "checkpoints" / kept
    recover_dir(folder)  # a selection killed between its renames left the old one aside
    if not folder.is_dir():
        raise CheckpointError(f"{sel} keeps {kept!r}, but {folder} is missing; {again}, or "
                              "judge a checkpoint by its folder")
    return str(folder)


def greedy_policy(agent: DQNAgent | EnsembleAgent):
    """A policy function for :func:`uavdqn.evaluation.metrics.evaluate`: the action of the
    largest Q-value."""
    def policy(frames: np.ndarray, goal: np.ndarray | None) -> np.ndarray:
        return agent.q_values(frames, goal).argmax(axis=1)
    return policy


def judged_env_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    """Options of the envs an agent of this config is judged on (its evaluation envs)."""
    return {**cfg.env_kwargs, **cfg.eval_env_kwargs}
