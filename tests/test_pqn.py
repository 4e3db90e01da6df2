"""PQN (``algorithm: pqn``): its Q(lambda) returns against a brute-force sum of n-step
returns, its rollout memory, its network, and a short real learning run."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from uavdqn.dqn.agent import DQNAgent
from uavdqn.dqn.config import ConfigError, TrainConfig
from uavdqn.dqn.loading import greedy_policy, load_agent
from uavdqn.dqn.pqn import RolloutMemory, q_lambda_returns
from uavdqn.dqn.trainer import train
from uavdqn.envs.rollout import RolloutStep
from uavdqn.evaluation.metrics import evaluate


def _lambda_return_reference(rewards, terminated, truncated, next_max_q, gamma, lam):
    """The lambda-return as its definition: a (1 - lambda) lambda^(n-1) weighted mean of the
    n-step returns, the rest of the weight on the longest the rollout holds; an n-step return
    stops growing where its episode ends (no bootstrap after a termination, a bootstrap from
    the final state after a truncation)."""
    steps, envs = rewards.shape

    def n_step(t, i, n):
        total = 0.0
        for k in range(n):
            total += gamma ** k * rewards[t + k, i]
            if terminated[t + k, i]:
                return total
            if truncated[t + k, i]:
                return total + gamma ** (k + 1) * next_max_q[t + k, i]
        return total + gamma ** n * next_max_q[t + n - 1, i]

    out = np.zeros((steps, envs))
    for i in range(envs):
        for t in range(steps):
            longest = steps - t
            out[t, i] = sum((1 - lam) * lam ** (n - 1) * n_step(t, i, n)
                            for n in range(1, longest)) \
                + lam ** (longest - 1) * n_step(t, i, longest)
    return out


@pytest.mark.parametrize("lam", [0.0, 0.65, 1.0])
def test_q_lambda_returns_are_the_weighted_n_step_returns(lam):
    rng = np.random.default_rng(0)
    steps, envs = 9, 40
    rewards = rng.normal(size=(steps, envs))
    ends = rng.random((steps, envs))
    terminated, truncated = ends < 0.12, (ends >= 0.12) & (ends < 0.2)
    next_max_q = rng.normal(size=(steps, envs))
    got = q_lambda_returns(rewards, terminated, truncated, next_max_q, 0.9, lam)
    want = _lambda_return_reference(rewards, terminated, truncated, next_max_q, 0.9, lam)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def _step(rewards, stepped, terminated=None):
    n = len(rewards)
    terminated = np.zeros(n, bool) if terminated is None else np.asarray(terminated)
    return RolloutStep(actions=np.zeros(n, np.int64), frames=np.zeros((n, 2, 2), np.uint8),
                       goals=None, rewards=np.asarray(rewards, np.float32),
                       terminated=terminated, truncated=np.zeros(n, bool), info={},
                       stepped=np.asarray(stepped), done=terminated & np.asarray(stepped))


def test_the_rollout_memory_leaves_out_reset_steps_and_serves_each_transition_once_per_epoch():
    memory = RolloutMemory(3, 2, 1, (2, 2), 0)
    rng = np.random.default_rng(0)
    for t in range(3):
        stacks = np.full((2, 1, 2, 2), 10 * t + np.arange(2)[:, None, None, None], np.uint8)
        memory.act(stacks, None, np.zeros((2, 9)), np.array([t, t]))
        # env 1 ends its episode at step 0: step 1 is its reset, no transition
        memory.result(_step([1.0, 2.0], [True, t != 1], terminated=[False, t == 0]))
    assert memory.full
    batches = list(memory.minibatches(np.zeros((2, 9)), 0.9, 0.5, epochs=2, count=2, rng=rng))
    assert not memory.full and len(batches) == 4
    for epoch in (batches[:2], batches[2:]):
        seen = sorted(int(s[0, 0, 0]) for b in epoch for s in b[0])
        assert seen == [0, 1, 10, 20, 21]  # env 1's reset step (11) is left out
    returns = {int(s[0, 0, 0]): float(r) for b in batches for s, r in zip(b[0], b[3])}
    assert returns[1] == pytest.approx(2.0)  # terminated: the reward alone


def test_bad_pqn_settings_are_refused_naming_the_fix():
    with pytest.raises(ConfigError, match=r"minibatches \(5\) must not exceed"):
        TrainConfig.load("paper-pqn", ["num_envs=2", "rollout_steps=2", "minibatches=5"])
    with pytest.raises(ConfigError, match="algorithm must be one of"):
        TrainConfig.load("paper-pqn", ["algorithm=ppo"])


def test_a_normalised_network_fits_fixed_targets():
    cfg = TrainConfig.load("paper-pqn", ["threads=1"])
    agent = DQNAgent(cfg, 9, (42, 42), 4)
    assert any(isinstance(m, torch.nn.LayerNorm) for m in agent.q.modules())
    assert any(isinstance(m, torch.nn.GroupNorm) for m in agent.q.modules())
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 256, (32, 4, 42, 42), dtype=np.uint8)
    goal = rng.normal(size=(32, 4)).astype(np.float32)
    actions, targets = rng.integers(0, 9, 32), rng.normal(size=32).astype(np.float32)
    first = agent.fit(frames, goal, actions, targets)["loss"]
    for _ in range(30):
        last = agent.fit(frames, goal, actions, targets)["loss"]
    assert last < 0.2 * first


def test_pqn_learns_the_tiny_city_and_its_agent_loads_with_its_network(tmp_path):
    """A short real learning run of PQN; the kept agent, loaded from its checkpoint with the
    normalised network its config names, is judged on episodes it was not chosen on. (With the
    tiny config's idle reward of 0 PQN learns to hover: research log, round AE.)"""
    run = tmp_path / "run"
    cfg = TrainConfig.load("tiny", [
        "algorithm=pqn", "layer_norm=true", "dueling=false", "num_envs=16", "rollout_steps=8",
        "learning_starts=0", "epsilon_fraction=0.3", "lr=0.0005", "adam_eps=1e-8",
        "q_lambda=0.65", "stop_success_rate=1.0", "threads=1", "total_steps=40000",
        "env_kwargs.reward_idle=-0.5"])
    train(cfg, run, progress=False)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["global_step"] > 0
    best, loaded, _ = load_agent(run / "checkpoints" / "best")
    assert loaded.algorithm == "pqn"
    assert any(isinstance(m, torch.nn.LayerNorm) for m in best.q.modules())
    again = evaluate(greedy_policy(best), cfg.env_id, episodes=10, seed=54_321,
                     env_kwargs=cfg.env_kwargs)
    assert again.success_rate >= 0.8, again
