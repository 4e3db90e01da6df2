"""The env worker process (``env_process``): the same steps as the in-process rollout, a
clear error when the child dies, and deterministic training runs."""

from __future__ import annotations

import os
import signal

import gymnasium as gym
import numpy as np
import pytest

from run_record import checkpoint_weights, episode_rows, same_weights
from uavdqn.dqn.config import TrainConfig
from uavdqn.dqn.trainer import train
from uavdqn.envs.rollout import Rollout
from uavdqn.envs.worker import RolloutWorker, WorkerError

OPTIONS = {"width": 24, "height": 24, "max_steps": 30, "observation": "inverse_depth",
           "progress": "path", "visible_bounds": True, "reward_shaping": "difference"}


def test_worker_steps_are_the_in_process_rollouts():
    """Step for step over episode ends and autoresets: frames, stacks, goal vectors, rewards,
    flags and events equal those of a Rollout flown in this process."""
    here = Rollout(gym.make_vec("uavdqn/RandomCity-v0", num_envs=3, **OPTIONS), 4)
    worker = RolloutWorker("uavdqn/RandomCity-v0", 3, OPTIONS, 4)
    try:
        assert worker.frame_shape == here.frame_shape == (24, 24)
        assert worker.single_observation_space == here.single_observation_space
        a, info_a = here.reset(seed=7)
        b, info_b = worker.reset(seed=7)
        assert np.array_equal(a, b) and np.array_equal(info_a["position"], info_b["position"])
        rng = np.random.default_rng(0)
        ends = 0
        for _ in range(70):
            actions = rng.integers(0, 9, 3)
            x, y = here.step(actions), worker.step(actions)
            for name in ("frames", "goals", "rewards", "terminated", "truncated", "stepped",
                         "done"):
                assert np.array_equal(getattr(x, name), getattr(y, name)), name
            assert list(x.info["event"]) == list(y.info["event"])
            assert np.array_equal(here.stacks, worker.stacks)
            assert np.array_equal(here.goals, worker.goals)
            ends += int(x.done.sum())
        assert ends >= 3  # the comparison crossed episode ends and autoresets
    finally:
        here.close()
        worker.close()


def test_a_dead_worker_is_one_clear_error():
    """When the child dies, the parent's next step raises WorkerError naming it, not a hang."""
    worker = RolloutWorker("uavdqn/TinyCity-v0", 2, {"width": 24, "height": 24}, 4)
    try:
        worker.reset(seed=0)
        os.kill(worker._process.pid, signal.SIGKILL)
        worker._process.join(timeout=10)
        with pytest.raises(WorkerError, match="env worker process died"):
            worker.step(np.zeros(2, dtype=np.int64))
    finally:
        worker.close()


def test_runs_with_the_env_worker_are_deterministic(tmp_path):
    """Two runs with ``env_process`` write the same weights and the same episode log, and the
    run learns from the worker's transitions (its loss and Q-values move)."""
    cfg = TrainConfig.load("tiny", ["total_steps=2500", "eval_interval=1250", "eval_episodes=4",
                                    "env_process=true", "checkpoint_interval=2500",
                                    "learning_starts=500"])
    runs = [tmp_path / "a", tmp_path / "b"]
    for run in runs:
        train(cfg, run, progress=False)
    ckpt = [p for p in (runs[0] / "checkpoints").iterdir() if p.name.startswith("step-")][-1]
    weights = [checkpoint_weights(r, ckpt.name) for r in runs]
    assert weights[0].keys() == weights[1].keys()
    assert same_weights(weights[0], weights[1])
    assert episode_rows(runs[0]) == episode_rows(runs[1]) and len(episode_rows(runs[0])) > 20


def test_dqn_learns_the_tiny_city_through_the_worker(tmp_path):
    """A short real learning run with ``env_process``: the best agent reaches the destination
    in at least 80% of fresh greedy episodes.

    Seed 1: with the worker the tiny city is learned by seeds 1 and 3 of 0-3, sequentially by
    0, 1 and 3 (``docs/research/README.md``); the sequential loop's test uses seed 0.
    """
    from uavdqn.dqn.loading import greedy_policy, load_agent
    from uavdqn.evaluation.metrics import evaluate

    cfg = TrainConfig.load("tiny", ["stop_success_rate=1.0", "env_process=true", "seed=1"])
    train(cfg, tmp_path / "run", progress=False)
    best, _, _ = load_agent(tmp_path / "run" / "checkpoints" / "best")
    again = evaluate(greedy_policy(best), cfg.env_id, episodes=10, seed=54_321,
                     env_kwargs=cfg.env_kwargs)
    assert again.success_rate >= 0.8, again
