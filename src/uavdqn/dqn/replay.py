"""The replay memory (the paper's memory management module): each frame stored once.

Observations arrive from a vector env as single frames; the Q-network sees stacks of the last
``stack`` frames. Like Dopamine's replay memory, we keep one ring of frames per sub-env and
rebuild the stacks at sample time, so a transition costs one 84x84 frame plus a few scalars
(Stable-Baselines3's buffer stores the whole stack twice).

The ring of sub-env e is a sequence of *slots*; slot t holds the frame the env returned at its
t-th step, and, once the agent has acted on it, that action, the reward, and whether the episode
then terminated or was truncated. Boundaries are handled where they happen:

- A stack never mixes episodes: frames before the episode's first slot are replaced by that
  first frame (as Gymnasium's ``FrameStackObservation`` pads at reset).
- Terminated transitions do not bootstrap; truncated ones do, from the final observation, which
  is stored (its slot holds no transition of its own).
- The vector env's autoreset step (``NEXT_STEP``) is not a transition: the final frame's slot
  stays without an action, and the reset frame opens a new episode.
- n-step returns stop at the end of an episode.

Sampling is proportional to a priority kept in a sum tree over all slots: 1 for every complete
transition under uniform replay, ``|TD error| ** alpha`` under prioritized replay, and 0 for
slots that are not (yet, or any longer) a complete transition.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numba as nb
import numpy as np


def available_memory_bytes() -> int | None:
    """Memory the OS says is available (Linux ``MemAvailable``), or None if unknown."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


@nb.njit(cache=True, nogil=True)
def _tree_update(tree, leaf_base, leaves, values):
    for k in range(leaves.shape[0]):
        i = leaf_base + leaves[k]
        delta = values[k] - tree[i]
        while i >= 1:
            tree[i] += delta
            i //= 2


@nb.njit(cache=True, nogil=True)
def _tree_sample(tree, leaf_base, targets):
    out = np.empty(targets.shape[0], dtype=np.int64)
    for k in range(targets.shape[0]):
        v = targets[k]
        i = 1
        while i < leaf_base:
            left = 2 * i
            if v < tree[left] or tree[left + 1] <= 0.0:
                i = left
            else:
                v -= tree[left]
                i = left + 1
        out[k] = i - leaf_base
    return out


class SumTree:
    """A binary sum tree over ``size`` leaves: update leaves, sample proportionally."""

    def __init__(self, size: int) -> None:
        self.leaf_base = 1 << max(1, int(np.ceil(np.log2(max(size, 2)))))
        self.tree = np.zeros(2 * self.leaf_base)
        self.size = size

    @property
    def total(self) -> float:
        """Sum of all leaves."""
        return float(self.tree[1])

    def leaves(self, idx: np.ndarray) -> np.ndarray:
        """Values of leaves ``idx``."""
        return self.tree[self.leaf_base + idx]

    def update(self, idx: np.ndarray, values: np.ndarray) -> None:
        """Set leaves ``idx`` to ``values`` (duplicates: the last one wins)."""
        _tree_update(self.tree, self.leaf_base, np.asarray(idx, dtype=np.int64),
                     np.asarray(values, dtype=np.float64))

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """n leaves drawn proportionally to their values (stratified)."""
        edges = (np.arange(n) + rng.random(n)) * (self.total / n)
        return np.minimum(_tree_sample(self.tree, self.leaf_base, edges), self.size - 1)


def stack_frames(frames: np.ndarray, env: np.ndarray, slots: np.ndarray) -> np.ndarray:
    """Stacks ``frames[env[b], slots[b, k]]`` (B, stack, H, W), stored channels-last.

    The result is a (B, stack, H, W) view of a (B, H, W, stack) array: the stacks read the same
    as ``frames[env[:, None], slots]``, but their memory is laid out like PyTorch's
    ``channels_last`` format, which a tensor made from the array keeps. oneDNN's convolutions
    run faster on that layout (bfloat16 outputs bit-identical, float32 ones within rounding);
    converting an ordinary stack there would cost a transposing copy. See
    ``benchmarks/train_speed.py``.
    """
    b, stack = slots.shape
    out = np.empty((b, *frames.shape[2:], stack), dtype=np.uint8)
    if stack == 4 and sys.byteorder == "little":
        _stack4_packed(frames, env, slots, out.view(np.uint32)[..., 0])
    else:
        _stack_channels_last(frames, env, slots, out)
    return out.transpose(0, 3, 1, 2)


@nb.njit(cache=True, nogil=True)
def _stack_channels_last(frames, env, slots, out):
    for b in range(slots.shape[0]):
        for k in range(slots.shape[1]):
            frame = frames[env[b], slots[b, k]]
            dst = out[b]
            for y in range(frame.shape[0]):
                for x in range(frame.shape[1]):
                    dst[y, x, k] = frame[y, x]


@nb.njit(cache=True, nogil=True)
def _stack4_packed(frames, env, slots, out32):
    # four frames per pixel as one little-endian uint32 word: a quarter of the stores
    for b in range(slots.shape[0]):
        f0 = frames[env[b], slots[b, 0]]
        f1 = frames[env[b], slots[b, 1]]
        f2 = frames[env[b], slots[b, 2]]
        f3 = frames[env[b], slots[b, 3]]
        dst = out32[b]
        for y in range(f0.shape[0]):
            for x in range(f0.shape[1]):
                dst[y, x] = (np.uint32(f0[y, x]) | (np.uint32(f1[y, x]) << 8)
                             | (np.uint32(f2[y, x]) << 16) | (np.uint32(f3[y, x]) << 24))


@dataclass
class Batch:
    """A sampled batch: stacks of frames, actions, n-step returns and bootstrap factors.

    ``discount`` is gamma ** k for a transition that bootstraps after k steps and 0 for one that
    terminated; ``weights`` are the importance-sampling weights (ones under uniform replay);
    ``index`` identifies the transitions for :meth:`ReplayMemory.update_priorities`.
    """

    obs: np.ndarray
    action: np.ndarray
    reward: np.ndarray
    next_obs: np.ndarray
    discount: np.ndarray
    weights: np.ndarray
    index: np.ndarray
    goal: np.ndarray | None = None
    next_goal: np.ndarray | None = None


class ReplayMemory:
    """Frame-deduplicating replay memory for a vector env of ``num_envs`` sub-envs.

    Args:
        capacity: transitions in total (split evenly among the sub-envs).
        num_envs: sub-envs writing to it.
        frame_shape: (H, W) of one gray frame.
        stack: frames per state.
        n_step: length of the returns.
        gamma: discount.
        goal_dim: size of a goal vector stored beside each frame (0 for none).
        prioritized: proportional prioritized replay (Schaul et al.) instead of uniform.
        alpha: priority exponent; beta: importance-sampling exponent (annealed by the caller).
        seed: sampling RNG seed.

    Raises:
        MemoryError: the capacity would not fit in the available RAM (checked before allocating).
    """

    def __init__(self, capacity: int, num_envs: int, frame_shape: tuple[int, int] = (84, 84),
                 stack: int = 4, n_step: int = 1, gamma: float = 0.99, goal_dim: int = 0,
                 prioritized: bool = False, alpha: float = 0.6, beta: float = 0.4,
                 seed: int | None = None) -> None:
        if capacity < num_envs * (stack + n_step + 2):
            raise ValueError(f"capacity {capacity} is too small for {num_envs} envs; it needs at "
                             f"least {num_envs * (stack + n_step + 2)} transitions")
        if n_step < 1 or stack < 1:
            raise ValueError("n_step and stack must be at least 1")
        self.num_envs = num_envs
        self.per_env = capacity // num_envs
        self.capacity = self.per_env * num_envs
        self.stack, self.n_step, self.gamma = stack, n_step, gamma
        self.prioritized, self.alpha, self.beta = prioritized, alpha, beta
        need = self.estimate_nbytes(self.capacity, frame_shape, goal_dim)
        avail = available_memory_bytes()
        if avail is not None and need > 0.9 * avail:
            raise MemoryError(
                f"a replay memory of {self.capacity:,} transitions needs {need / 2**30:.2f} GiB "
                f"but only {avail / 2**30:.2f} GiB of RAM is available; lower buffer_size")
        shape = (num_envs, self.per_env)
        self.frames = np.zeros((*shape, *frame_shape), dtype=np.uint8)
        self.goals = np.zeros((*shape, goal_dim), dtype=np.float32) if goal_dim else None
        self.action = np.zeros(shape, dtype=np.uint8)
        self.reward = np.zeros(shape, dtype=np.float32)
        self.terminated = np.zeros(shape, dtype=bool)
        self.truncated = np.zeros(shape, dtype=bool)
        self.has_action = np.zeros(shape, dtype=bool)
        self.episode_start = np.zeros(shape, dtype=np.int64)  # absolute slot of the episode's
        self.written = np.zeros(num_envs, dtype=np.int64)      # first frame; slots written
        self.tree = SumTree(self.capacity)
        self.max_priority = 1.0
        self.rng = np.random.default_rng(seed)
        self._pending: list[list[int]] = [[] for _ in range(num_envs)]

    @staticmethod
    def estimate_nbytes(capacity: int, frame_shape: tuple[int, int] = (84, 84),
                        goal_dim: int = 0) -> int:
        """Bytes that a memory of ``capacity`` transitions allocates."""
        per = int(np.prod(frame_shape)) + 4 * goal_dim + 1 + 4 + 1 + 1 + 1 + 8 + 2 * 8
        return capacity * per

    @property
    def nbytes(self) -> int:
        """Bytes held by the memory's arrays."""
        arrays = [self.frames, self.action, self.reward, self.terminated, self.truncated,
                  self.has_action, self.episode_start, self.tree.tree]
        if self.goals is not None:
            arrays.append(self.goals)
        return int(sum(a.nbytes for a in arrays))

    def __len__(self) -> int:
        """Number of slots written and still held (an upper bound on sampleable transitions)."""
        return int(np.minimum(self.written, self.per_env).sum())

    @property
    def sampleable(self) -> bool:
        """Whether :meth:`sample` can draw: some transition is complete (its n steps, or its
        episode's end, are written)."""
        return self.tree.total > 0

    # ------------------------------------------------------------------ writing
    def _slot(self, env: int, t: int) -> tuple[int, int]:
        return env, t % self.per_env

    def _leaf(self, env: int, t: int) -> int:
        return env * self.per_env + t % self.per_env

    def start(self, frames: np.ndarray, goals: np.ndarray | None = None,
              envs: np.ndarray | None = None) -> None:
        """Store the first frame of a new episode for ``envs`` (default all)."""
        envs = np.arange(self.num_envs) if envs is None else np.asarray(envs)
        for k, e in enumerate(envs):
            self._close_episode(int(e))
            self._write_frame(int(e), frames[k], None if goals is None else goals[k], True)

    def add(self, actions: np.ndarray, rewards: np.ndarray, terminated: np.ndarray,
            truncated: np.ndarray, next_frames: np.ndarray, next_goals: np.ndarray | None,
            reset_step: np.ndarray) -> None:
        """Record one vector env step.

        Args:
            actions: (N,) the actions taken on the last stored frames.
            rewards, terminated, truncated: what the env returned.
            next_frames: (N, H, W) the frames the env returned.
            reset_step: (N,) True where this was the autoreset step of a sub-env, whose action
                was ignored and whose returned frame starts a new episode.
        """
        for e in range(self.num_envs):
            if reset_step[e]:
                self._close_episode(e)
                self._write_frame(e, next_frames[e], None if next_goals is None
                                  else next_goals[e], True)
                continue
            t = self.written[e] - 1
            slot = self._slot(e, t)
            self.action[slot] = actions[e]
            self.reward[slot] = rewards[e]
            self.terminated[slot] = terminated[e]
            self.truncated[slot] = truncated[e]
            self.has_action[slot] = True
            self._pending[e].append(t)
            self._write_frame(e, next_frames[e], None if next_goals is None else next_goals[e],
                              False)
            if terminated[e] or truncated[e]:
                self._close_episode(e)
            else:
                self._release(e, keep=self.n_step - 1)

    def _write_frame(self, e: int, frame: np.ndarray, goal, new_episode: bool) -> None:
        t = self.written[e]
        slot = self._slot(e, t)
        # the slot being overwritten, and the one whose stack would now reach a lost frame
        lost = [t - self.per_env, t - self.per_env + self.stack]
        for old in lost:
            if old >= 0:
                self.tree.update(np.array([self._leaf(e, old)]), np.zeros(1))
        self.frames[slot] = frame
        if self.goals is not None:
            self.goals[slot] = goal
        self.has_action[slot] = False
        self.terminated[slot] = False
        self.truncated[slot] = False
        self.episode_start[slot] = t if new_episode else self.episode_start[self._slot(e, t - 1)]
        self.written[e] = t + 1

    def _release(self, e: int, keep: int) -> None:
        """Make pending transitions of env e sampleable, keeping the last ``keep`` back until
        their n-step window is complete."""
        pending = self._pending[e]
        ready = pending[: max(0, len(pending) - keep)]
        if ready:
            oldest_ok = self.written[e] - self.per_env + self.stack
            ready = [t for t in ready if t >= oldest_ok]
            leaves = np.array([self._leaf(e, t) for t in ready], dtype=np.int64)
            if len(leaves):
                self.tree.update(leaves, np.full(len(leaves), self.max_priority ** self.alpha
                                                 if self.prioritized else 1.0))
            self._pending[e] = pending[max(0, len(pending) - keep):]

    def _close_episode(self, e: int) -> None:
        self._release(e, keep=0)
        self._pending[e] = []

    # ------------------------------------------------------------------ reading
    def _stack(self, env: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Stacks (B, stack, H, W) ending at absolute slots t, padded within the episode.

        The stacks are stored channels-last (see :func:`stack_frames`)."""
        start = self.episode_start[env, t % self.per_env]
        offs = np.arange(-self.stack + 1, 1)
        ts = np.maximum(t[:, None] + offs[None, :], start[:, None])
        return stack_frames(self.frames, env, ts % self.per_env)

    def sample(self, batch_size: int) -> Batch:
        """A batch of transitions with n-step returns, drawn by priority."""
        if not self.sampleable:
            raise ValueError("the replay memory holds no complete transition yet")
        leaves = self.tree.sample(batch_size, self.rng)
        env = leaves // self.per_env
        pos = leaves % self.per_env
        # absolute slot numbers: the most recent write at this position
        base = self.written[env] - 1
        t = base - ((base - pos) % self.per_env)
        ret = np.zeros(batch_size, dtype=np.float64)
        discount = np.ones(batch_size, dtype=np.float64)
        alive = np.ones(batch_size, dtype=bool)
        last = t.copy()
        for k in range(self.n_step):
            tk = t + k
            slot = (env, tk % self.per_env)
            step_ok = alive & self.has_action[slot] & (tk < self.written[env] - 1)
            ret += np.where(step_ok, discount * self.reward[slot], 0.0)
            discount = np.where(step_ok, discount * self.gamma, discount)
            last = np.where(step_ok, tk, last)
            term = step_ok & self.terminated[slot]
            trunc = step_ok & self.truncated[slot]
            discount = np.where(term, 0.0, discount)
            alive = step_ok & ~term & ~trunc
        nxt = last + 1
        obs = self._stack(env, t)
        next_obs = self._stack(env, nxt)
        if self.prioritized:
            p = self.tree.leaves(leaves) / self.tree.total
            weights = (len(self) * p) ** (-self.beta)
            weights = weights / weights.max()
        else:
            weights = np.ones(batch_size)
        goal = next_goal = None
        if self.goals is not None:
            goal = self.goals[env, t % self.per_env]
            next_goal = self.goals[env, nxt % self.per_env]
        return Batch(obs=obs, action=self.action[env, t % self.per_env].astype(np.int64),
                     reward=ret.astype(np.float32), next_obs=next_obs,
                     discount=discount.astype(np.float32), weights=weights.astype(np.float32),
                     index=leaves, goal=goal, next_goal=next_goal)

    def update_priorities(self, index: np.ndarray, td_error: np.ndarray) -> None:
        """Prioritized replay: set the sampled transitions' priorities from their TD errors."""
        if not self.prioritized:
            return
        p = np.abs(td_error) + 1e-6
        self.max_priority = max(self.max_priority, float(p.max()))
        alive = self.tree.leaves(index) > 0  # not overwritten since it was sampled
        self.tree.update(index[alive], p[alive] ** self.alpha)
