"""Learning for real: our DQN learns the tiny city, a seed's training is deterministic, and
Stable-Baselines3's DQN trains on our env."""

from __future__ import annotations

import csv
import json

import gymnasium as gym
import numpy as np

from run_record import checkpoint_weights, episode_rows, same_weights
from uavdqn.dqn.config import TrainConfig
from uavdqn.dqn.loading import greedy_policy, load_agent
from uavdqn.dqn.trainer import train
from uavdqn.evaluation.metrics import evaluate


def test_dqn_learns_the_tiny_city(tmp_path):
    """A short real learning run: at least 80% of greedy episodes reach the destination.

    It stops early once an evaluation is perfect; the kept best agent is then judged again on
    episodes it was not selected on.
    """
    run = tmp_path / "run"
    cfg = TrainConfig.load("tiny", ["stop_success_rate=1.0"])
    result = train(cfg, run, progress=False)
    evals = list(csv.DictReader((run / "evals.csv").open()))
    summary = json.loads((run / "summary.json").read_text())
    # an early stop means a perfect evaluation before total_steps, and nothing else does
    perfect = float(evals[-1]["success_rate"]) == 1.0 and result.global_step < cfg.total_steps
    assert summary["stopped_early"] == perfect
    # checkpoints/best holds the best row of evals.csv (success first, then fewer collisions)
    best, _, ckpt = load_agent(run / "checkpoints" / "best")
    kept = json.loads((ckpt / "state.json").read_text())["eval"]
    top = max(evals, key=lambda r: (float(r["success_rate"]), -float(r["failure_rate"])))
    assert (kept["success_rate"], kept["failure_rate"]) == \
        (float(top["success_rate"]), float(top["failure_rate"]))
    again = evaluate(greedy_policy(best), cfg.env_id, episodes=10, seed=54_321,
                     env_kwargs=cfg.env_kwargs)
    assert again.success_rate >= 0.8, again


def _short_random_city_run(run, seed: int):
    """A short run of the shipped unseen-city config (every option it uses: mixed cities,
    prioritized 5-step replay, the trail and action memory), its final weights and its episode
    log without the wall-clock column."""
    cfg = TrainConfig.load("random-city", [
        f"seed={seed}", "num_envs=4", "total_steps=1200", "learning_starts=400",
        "buffer_size=2000", "eval_interval=0", "eval_episodes=2", "select_top=0",
        "checkpoint_interval=1200", "target_update_interval=400", "threads=1"])
    train(cfg, run, progress=False)
    return checkpoint_weights(run), episode_rows(run)


def test_training_is_deterministic_for_a_seed(tmp_path):
    """Two runs with the same seed write the same weights bit for bit and the same episode log;
    another seed writes others. (Round N's 600,000-step runs, trained again 10 hours later,
    were byte-identical too: docs/research/README.md.)"""
    a_w, a_rows = _short_random_city_run(tmp_path / "a", seed=3)
    b_w, b_rows = _short_random_city_run(tmp_path / "b", seed=3)
    c_w, c_rows = _short_random_city_run(tmp_path / "c", seed=4)
    assert a_w.keys() == b_w.keys() and len(a_rows) > 10
    assert same_weights(a_w, b_w)
    assert a_rows == b_rows
    assert a_rows != c_rows
    assert not same_weights(a_w, c_w)


def test_stable_baselines3_dqn_trains_on_our_env():
    """SB3's DQN runs unchanged on a uavdqn env: what it stores are our observations and the
    paper's rewards."""
    from stable_baselines3 import DQN

    env = gym.make("uavdqn/TinyCity-v0", width=42, height=42, max_steps=30)
    model = DQN("CnnPolicy", env, buffer_size=500, learning_starts=100, batch_size=16,
                train_freq=4, verbose=0, seed=0, policy_kwargs={"normalize_images": True})
    model.learn(total_timesteps=300)
    buffer = model.replay_buffer
    assert buffer.size() == 300 and model.num_timesteps == 300
    assert set(np.unique(buffer.rewards[:300])) <= {1.0, -2.0, -20.0, 20.0, 0.0}
    first = env.reset(seed=0)[0]
    assert buffer.observations.shape[-3:] in (first.shape, first.shape[::-1])
