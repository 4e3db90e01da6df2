"""Trained agents back from disk, and the greedy policies that fly them.

:func:`load_agent` takes a run folder (its latest checkpoint), a checkpoint folder or an
ensemble folder (:mod:`uavdqn.dqn.ensemble`) and returns a ready agent with its config. The
network's shape (actions, frame size, goal size) is read from the checkpoint; checkpoints
written before it recorded them are measured on their env instead. :func:`greedy_policy` turns
an agent into a policy for :func:`uavdqn.evaluation.metrics.evaluate`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from uavdqn.dqn.agent import DQNAgent
from uavdqn.dqn.checkpoint import CheckpointError, load_weights, read_state, resolve_checkpoint
from uavdqn.dqn.config import TrainConfig
from uavdqn.dqn.ensemble import EnsembleAgent, is_ensemble, read_manifest


def network_shape(state: dict[str, Any], cfg: TrainConfig) -> dict[str, Any]:
    """``{"n_actions", "frame", "goal_dim"}`` of a checkpoint's network: as recorded, or (for
    checkpoints that predate the record) measured on the env it was trained on."""
    shape = state.get("network")
    if isinstance(shape, dict):
        return shape
    import gymnasium as gym

    import uavdqn  # noqa: F401  (registers the envs)

    env = gym.make(cfg.env_id, **cfg.env_kwargs)
    space, n = env.observation_space, int(env.action_space.n)
    env.close()
    image = space["image"] if isinstance(space, gym.spaces.Dict) else space
    goal_dim = int(space["goal"].shape[0]) if isinstance(space, gym.spaces.Dict) else 0
    return {"n_actions": n, "frame": list(image.shape[:2]), "goal_dim": goal_dim}


def load_agent(path: str | Path, device: str = "cpu"
               ) -> tuple[DQNAgent | EnsembleAgent, TrainConfig, Path]:
    """The trained agent of a run folder (latest checkpoint), a checkpoint folder or an
    ensemble folder.

    Returns (agent, its config, the checkpoint folder). Refuses, with
    :class:`~uavdqn.dqn.checkpoint.CheckpointError`, anything that is not a valid checkpoint.
    """
    if is_ensemble(path):
        return load_ensemble(path, device)
    ckpt = resolve_checkpoint(path)
    state = read_state(ckpt)
    cfg = TrainConfig.from_dict(state["config"], where=str(ckpt / "state.json"))
    shape = network_shape(state, cfg)
    agent = DQNAgent(cfg, int(shape["n_actions"]), tuple(shape["frame"]),
                     int(shape["goal_dim"]), device)
    load_weights(agent, ckpt, optimizer=False)
    return agent, cfg, ckpt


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


def greedy_policy(agent: DQNAgent | EnsembleAgent):
    """A policy function for :func:`uavdqn.evaluation.metrics.evaluate`: the action of the
    largest Q-value."""
    def policy(frames: np.ndarray, goal: np.ndarray | None) -> np.ndarray:
        return agent.q_values(frames, goal).argmax(axis=1)
    return policy


def judged_env_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    """Options of the envs an agent of this config is judged on (its evaluation envs)."""
    return {**cfg.env_kwargs, **cfg.eval_env_kwargs}
