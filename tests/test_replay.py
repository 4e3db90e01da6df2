"""Replay memory: storage cost, boundaries, n-step returns, prioritized sampling."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from uavdqn.dqn import replay as replay_module
from uavdqn.dqn.replay import ReplayMemory, SumTree, stack_frames

H = W = 6


def frame(env: int, episode: int, step: int) -> np.ndarray:
    """A frame that says where it came from."""
    f = np.zeros((H, W), dtype=np.uint8)
    f[0, 0], f[0, 1], f[0, 2] = env, episode, step
    return f


class Stream:
    """Drives a memory like the trainer does with a NEXT_STEP vector env of scripted episodes.

    Episode e of env i lasts ``lengths[i][e]`` steps and ends terminated if ``ends[i][e]`` is
    "term", truncated if "trunc". Reward of step k is 100 * episode + k.
    """

    def __init__(self, memory: ReplayMemory, lengths, ends):
        self.m, self.lengths, self.ends = memory, lengths, ends
        n = memory.num_envs
        self.ep = [0] * n
        self.k = [0] * n
        self.reset_step = np.zeros(n, dtype=bool)
        memory.start(np.stack([frame(i, 0, 0) for i in range(n)]))

    def step(self):
        n = self.m.num_envs
        frames, rew = [], np.zeros(n)
        term, trunc = np.zeros(n, bool), np.zeros(n, bool)
        for i in range(n):
            if self.reset_step[i]:
                self.ep[i] += 1
                self.k[i] = 0
                frames.append(frame(i, self.ep[i], 0))
                continue
            rew[i] = 100 * self.ep[i] + self.k[i]
            self.k[i] += 1
            frames.append(frame(i, self.ep[i], self.k[i]))
            e = self.ep[i] % len(self.lengths[i])
            if self.k[i] == self.lengths[i][e]:
                term[i] = self.ends[i][e] == "term"
                trunc[i] = self.ends[i][e] == "trunc"
        self.m.add(np.full(n, 3), rew, term, trunc, np.stack(frames), None, self.reset_step)
        self.reset_step = term | trunc


def test_memory_per_transition_is_about_one_frame():
    m = ReplayMemory(10_000, 4, (84, 84), stack=4)
    assert m.nbytes / m.capacity <= 1.25 * 84 * 84
    assert m.nbytes == pytest.approx(ReplayMemory.estimate_nbytes(m.capacity), rel=0.35)


def test_refuses_a_capacity_that_does_not_fit_before_allocating(monkeypatch):
    monkeypatch.setattr(replay_module, "available_memory_bytes", lambda: 1 << 30)
    with pytest.raises(MemoryError, match="lower buffer_size"):
        ReplayMemory(10_000_000, 4, (84, 84))


def _check_batch(b, stack, gamma, n_step):
    for j in range(len(b.action)):
        obs, nxt = b.obs[j], b.next_obs[j]
        env, ep = int(obs[-1, 0, 0]), int(obs[-1, 0, 1])
        # one episode per stack, consecutive steps, padding repeats the first frame
        assert (obs[:, 0, 0] == env).all() and (obs[:, 0, 1] == ep).all()
        steps = obs[:, 0, 2].astype(int)
        assert (np.diff(steps) <= 1).all() and (np.diff(steps) >= 0).all()
        assert (np.diff(steps) == 0).sum() == 0 or steps[0] == 0
        # the next state continues the same episode: the autoreset step is never a transition
        assert nxt[-1, 0, 1] == ep and nxt[-1, 0, 0] == env
        k = int(nxt[-1, 0, 2]) - int(steps[-1])
        assert 1 <= k <= n_step
        start = int(steps[-1])
        expected = sum(gamma ** i * (100 * ep + start + i) for i in range(k))
        assert b.reward[j] == pytest.approx(expected, rel=1e-5)
        assert b.discount[j] == pytest.approx(gamma ** k) or b.discount[j] == 0.0


@pytest.mark.parametrize("n_step", [1, 3])
def test_stacks_never_mix_episodes_and_autoreset_steps_are_not_transitions(n_step):
    m = ReplayMemory(400, 2, (H, W), stack=4, n_step=n_step, gamma=0.9, seed=0)
    s = Stream(m, lengths=[[2, 5, 1], [7, 3]], ends=[["term", "trunc", "term"], ["trunc", "term"]])
    for _ in range(60):
        s.step()
    _check_batch(m.sample(512), 4, 0.9, n_step)


def test_terminated_does_not_bootstrap_truncated_does():
    m = ReplayMemory(200, 1, (H, W), stack=2, n_step=1, gamma=0.5, seed=0)
    s = Stream(m, lengths=[[3, 3]], ends=[["term", "trunc"]])
    for _ in range(8):
        s.step()
    b = m.sample(256)
    last_of_episode = b.next_obs[:, -1, 0, 2] == 3
    ep = b.obs[:, -1, 0, 1]
    assert (b.discount[last_of_episode & (ep == 0)] == 0).all()
    assert (b.discount[last_of_episode & (ep == 1)] == 0.5).all()
    # truncated: the next state is the stored final observation (step 3 of episode 1)
    assert (b.next_obs[last_of_episode & (ep == 1), -1, 0, 2] == 3).all()
    assert (last_of_episode & (ep == 1)).any() and (last_of_episode & (ep == 0)).any()


def test_n_step_returns_match_hand_computed_values():
    m = ReplayMemory(100, 1, (H, W), stack=1, n_step=3, gamma=0.5, seed=0)
    s = Stream(m, lengths=[[4, 100]], ends=[["term", "term"]])
    for _ in range(9):
        s.step()
    b = m.sample(200)
    got = {(int(o[-1, 0, 1]), int(o[-1, 0, 2])): (r, d) for o, r, d in
           zip(b.obs, b.reward, b.discount)}
    # episode 0: rewards 0, 1, 2, 3 then terminal
    assert got[(0, 0)] == pytest.approx((0 + 0.5 * 1 + 0.25 * 2, 0.125))
    assert got[(0, 1)] == pytest.approx((1 + 0.5 * 2 + 0.25 * 3, 0.0))
    assert got[(0, 3)] == pytest.approx((3, 0.0))
    # episode 1 (rewards 100, 101, ...): only transitions with 3 steps ahead are sampled
    assert got[(1, 0)] == pytest.approx((100 + 0.5 * 101 + 0.25 * 102, 0.125))
    assert (1, 3) not in got  # its window is not complete yet


def test_wraparound_keeps_stacks_consistent():
    m = ReplayMemory(64, 2, (H, W), stack=4, n_step=2, gamma=0.9, seed=1)
    s = Stream(m, lengths=[[9, 4], [13]], ends=[["term", "trunc"], ["trunc"]])
    for _ in range(500):
        s.step()
    _check_batch(m.sample(512), 4, 0.9, 2)


def test_sum_tree_samples_proportionally():
    tree = SumTree(5)
    tree.update(np.arange(5), np.array([1.0, 0.0, 2.0, 0.0, 7.0]))
    draws = tree.sample(100_000, np.random.default_rng(0))
    freq = np.bincount(draws, minlength=5) / len(draws)
    np.testing.assert_allclose(freq, [0.1, 0, 0.2, 0, 0.7], atol=0.01)


def test_prioritized_replay_prefers_large_td_errors():
    m = ReplayMemory(200, 1, (H, W), stack=1, n_step=1, prioritized=True, alpha=1.0, seed=0)
    s = Stream(m, lengths=[[1000]], ends=[["term"]])
    for _ in range(50):
        s.step()
    b = m.sample(64)
    m.update_priorities(b.index, np.where(b.obs[:, -1, 0, 2] == 10, 100.0, 0.01))
    b = m.sample(1000)
    assert (b.obs[:, -1, 0, 2] == 10).mean() > 0.8
    assert b.weights.max() == pytest.approx(1.0) and b.weights.min() < 0.1


@pytest.mark.parametrize("stack", [1, 3, 4, 5])
def test_stacks_are_the_indexed_frames_laid_out_channels_last(stack):
    """The packed four-frame path and the general one both read as plain fancy indexing, and a
    tensor made from the result is channels-last (the layout the convolutions are fast on)."""
    rng = np.random.default_rng(stack)
    frames = rng.integers(0, 256, (3, 40, 7, 9), dtype=np.uint8)
    env = rng.integers(0, 3, 11)
    slots = rng.integers(0, 40, (11, stack))
    got = stack_frames(frames, env, slots)
    np.testing.assert_array_equal(got, frames[env[:, None], slots])
    assert torch.as_tensor(got).is_contiguous(memory_format=torch.channels_last)
