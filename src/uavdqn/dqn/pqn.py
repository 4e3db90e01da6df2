"""PQN's memory: the rollout just flown and its Q(lambda) returns (``algorithm: pqn``).

Parallelised Q-Network (Gallici et al. 2024, "Simplifying Deep Temporal Difference
Learning") keeps no replay memory and no target network. Every env flies ``rollout_steps``
steps with the epsilon-greedy online network; the Q-values of that acting pass give each
step's bootstrap, max_a Q(s', a), and the returns are computed backwards through the rollout:

    G_t = r_t                                              after a termination
    G_t = r_t + gamma max_a Q(s_{t+1}, a)                  after a truncation, or at the end
    G_t = r_t + gamma ((1 - lambda) max_a Q(s_{t+1}, a) + lambda G_{t+1})   otherwise

The learner then fits Q(s_t, a_t) to G_t over ``update_epochs`` passes of ``minibatches``
shuffled minibatches (:meth:`uavdqn.dqn.agent.DQNAgent.fit`), and the rollout is dropped.
Normalised layers (``layer_norm``) are what keep this stable without a target network.

Under the vector env's ``NEXT_STEP`` autoreset the step after an episode ends is a reset and
no transition (:class:`~uavdqn.envs.rollout.RolloutStep` ``stepped`` is False): it is left out
of the minibatches, and no return runs through it, since the step before it ended an episode.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from uavdqn.envs.rollout import RolloutStep


def q_lambda_returns(rewards: np.ndarray, terminated: np.ndarray, truncated: np.ndarray,
                     next_max_q: np.ndarray, gamma: float, lam: float) -> np.ndarray:
    """Q(lambda) returns (T, N) of a rollout's rewards (T, N); ``next_max_q[t]`` is
    max_a Q(s_{t+1}, a) of each env (the last row: of the state the rollout ended in)."""
    out = np.zeros(rewards.shape, dtype=np.float64)
    following = next_max_q[-1].astype(np.float64)
    for t in reversed(range(rewards.shape[0])):
        mixed = next_max_q[t] if t == rewards.shape[0] - 1 else \
            (1.0 - lam) * next_max_q[t] + lam * following
        bootstrap = np.where(truncated[t], next_max_q[t], mixed)
        out[t] = rewards[t] + gamma * np.where(terminated[t], 0.0, bootstrap)
        following = out[t]
    return out


class RolloutMemory:
    """The last ``steps`` steps of ``num_envs`` envs: what each acted on, the Q-values of the
    acting pass and what the env returned."""

    def __init__(self, steps: int, num_envs: int, stack: int, frame: tuple[int, int],
                 goal_dim: int) -> None:
        self.steps = steps
        self.stacks = np.zeros((steps, num_envs, stack, *frame), dtype=np.uint8)
        self.goals = np.zeros((steps, num_envs, goal_dim), dtype=np.float32) if goal_dim \
            else None
        self.actions = np.zeros((steps, num_envs), dtype=np.int64)
        self.max_q = np.zeros((steps + 1, num_envs), dtype=np.float32)
        self.rewards = np.zeros((steps, num_envs), dtype=np.float32)
        self.terminated = np.zeros((steps, num_envs), dtype=bool)
        self.truncated = np.zeros((steps, num_envs), dtype=bool)
        self.stepped = np.zeros((steps, num_envs), dtype=bool)
        self.size = 0

    @property
    def full(self) -> bool:
        """Whether the rollout holds ``steps`` steps (time to learn)."""
        return self.size == self.steps

    def act(self, stacks: np.ndarray, goals: np.ndarray | None, q: np.ndarray,
            actions: np.ndarray) -> None:
        """Record the state each env acts on, its Q-values' maximum and the action."""
        t = self.size
        self.stacks[t] = stacks
        if self.goals is not None:
            self.goals[t] = goals
        self.max_q[t] = q.max(axis=1)
        self.actions[t] = actions

    def result(self, out: RolloutStep) -> None:
        """Record what the step returned; the rollout grows by one step."""
        t = self.size
        self.rewards[t], self.stepped[t] = out.rewards, out.stepped
        self.terminated[t] = out.terminated & out.stepped
        self.truncated[t] = out.truncated & out.stepped
        self.size += 1

    def minibatches(self, last_q: np.ndarray, gamma: float, lam: float, epochs: int,
                    count: int, rng: np.random.Generator
                    ) -> Iterator[tuple[np.ndarray, np.ndarray | None, np.ndarray, np.ndarray]]:
        """(stacks, goals, actions, returns) of ``count`` shuffled minibatches per epoch, for
        ``epochs`` epochs, of the rollout's transitions; ``last_q`` (N, A) are the Q-values of
        the state it ended in. The rollout is emptied."""
        self.max_q[self.steps] = last_q.max(axis=1)
        returns = q_lambda_returns(self.rewards, self.terminated, self.truncated,
                                   self.max_q[1:], gamma, lam).astype(np.float32)
        keep = self.stepped.reshape(-1)
        stacks = self.stacks.reshape(-1, *self.stacks.shape[2:])[keep]
        goals = None if self.goals is None else self.goals.reshape(-1, self.goals.shape[2])[keep]
        actions, returns = self.actions.reshape(-1)[keep], returns.reshape(-1)[keep]
        self.size = 0
        for _ in range(epochs):
            for part in np.array_split(rng.permutation(len(actions)), count):
                yield (stacks[part], None if goals is None else goals[part], actions[part],
                       returns[part])
