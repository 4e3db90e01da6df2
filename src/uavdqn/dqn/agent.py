"""The DQN learner: online and target Q-networks, epsilon-greedy acting, one gradient step.

Targets: ``y = R_n + discount * Q_target(s_n, a*)`` with ``a* = argmax_a Q_online(s_n, a)``
under Double DQN (van Hasselt et al.) or ``argmax_a Q_target`` otherwise; ``R_n`` and
``discount`` (gamma ** n, or 0 after a termination) come from the replay memory. Loss: Huber,
weighted by the prioritized-replay importance weights; Adam; gradient clipping by norm; a hard
target update every ``target_update_interval`` env steps (called by the trainer). Under
``algorithm: pqn`` the trainer calls :meth:`DQNAgent.fit` instead, towards the Q(lambda)
returns of :mod:`uavdqn.dqn.pqn`, and the target network is never used.
"""

from __future__ import annotations

import copy

import numpy as np
import torch
from torch.nn import functional

from uavdqn.dqn.config import TrainConfig
from uavdqn.dqn.networks import QNetwork, bf16_is_fast, whole_padding
from uavdqn.dqn.replay import Batch
from uavdqn.runtime import ensure_threads


def double_dqn_targets(q_online_next: torch.Tensor, q_target_next: torch.Tensor,
                       reward: torch.Tensor, discount: torch.Tensor,
                       double: bool = True) -> torch.Tensor:
    """Bootstrapped targets from next-state Q-values (B, A) of both networks."""
    if double:
        best = q_online_next.argmax(dim=1, keepdim=True)
        next_value = q_target_next.gather(1, best).squeeze(1)
    else:
        next_value = q_target_next.max(dim=1).values
    return reward + discount * next_value


class DQNAgent:
    """Online/target networks and their optimiser."""

    def __init__(self, config: TrainConfig, n_actions: int, frame: tuple[int, int],
                 goal_dim: int = 0, device: str = "cpu",
                 pad: tuple[int, int, int, int] | None = None) -> None:
        ensure_threads()  # the command's choice, or UAVDQN_THREADS, or all usable cores
        self.config = config
        self.n_actions = n_actions
        self.frame = tuple(frame)
        self.goal_dim = goal_dim
        # a new agent reads every pixel; a loaded one keeps the padding it was trained with
        self.pad = whole_padding(self.frame) if pad is None else tuple(pad)
        self.device = torch.device(device)
        bf16 = config.bf16_convs == "on" or (config.bf16_convs == "auto"
                                             and bf16_is_fast(self.device))
        self.q = QNetwork(n_actions, config.frame_stack, frame, goal_dim, config.dueling,
                          config.hidden, bf16_convs=bf16, pad=self.pad,
                          norm=config.layer_norm).to(self.device)
        self.target = copy.deepcopy(self.q)
        self.target.requires_grad_(False)
        # fused Adam: one pass over each tensor (the step is memory-bound on a CPU)
        self.optimizer = torch.optim.Adam(self.q.parameters(), lr=config.lr, eps=config.adam_eps,
                                          fused=True)
        self.updates = 0

    def _tensor(self, x: np.ndarray | None, dtype=None) -> torch.Tensor | None:
        if x is None:
            return None
        return torch.as_tensor(x, device=self.device, dtype=dtype)

    @torch.no_grad()
    def _forward(self, net: QNetwork, frames: np.ndarray, goal: np.ndarray | None) -> np.ndarray:
        return net(self._tensor(frames), self._tensor(goal, torch.float32)).cpu().numpy()

    def q_values(self, frames: np.ndarray, goal: np.ndarray | None = None) -> np.ndarray:
        """Q-values (N, A) of the online network for a batch of stacks (N, stack, H, W) uint8."""
        return self._forward(self.q, frames, goal)

    def act(self, frames: np.ndarray, goal: np.ndarray | None, epsilon: float,
            rng: np.random.Generator) -> np.ndarray:
        """Epsilon-greedy actions for N states in one forward pass."""
        return self.explore(self.q_values(frames, goal), epsilon, rng)

    def explore(self, q: np.ndarray, epsilon: float, rng: np.random.Generator) -> np.ndarray:
        """Epsilon-greedy actions for Q-values (N, A) already computed."""
        greedy = q.argmax(axis=1)
        explore = rng.random(len(greedy)) < epsilon
        return np.where(explore, rng.integers(0, self.n_actions, len(greedy)), greedy)

    def learn(self, batch: Batch) -> dict[str, float | np.ndarray]:
        """One gradient step on a replay batch; returns loss, mean Q and the TD errors."""
        cfg = self.config
        obs = self._tensor(batch.obs)
        next_obs = self._tensor(batch.next_obs)
        goal = self._tensor(batch.goal, torch.float32)
        next_goal = self._tensor(batch.next_goal, torch.float32)
        with torch.no_grad():
            q_target_next = self.target(next_obs, next_goal)
            q_online_next = self.q(next_obs, next_goal) if cfg.double_dqn else q_target_next
            y = double_dqn_targets(q_online_next, q_target_next, self._tensor(batch.reward),
                                   self._tensor(batch.discount), cfg.double_dqn)
        q = self.q(obs, goal).gather(1, self._tensor(batch.action).unsqueeze(1)).squeeze(1)
        td = y - q
        huber = functional.smooth_l1_loss(q, y, reduction="none")
        loss = (self._tensor(batch.weights) * huber).mean()
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.q.parameters(), cfg.max_grad_norm)
        self.optimizer.step()
        self.updates += 1
        return {"loss": float(loss.detach()), "q_mean": float(q.detach().mean()),
                "td_error": td.detach().cpu().numpy()}

    def fit(self, frames: np.ndarray, goal: np.ndarray | None, actions: np.ndarray,
            targets: np.ndarray) -> dict[str, float]:
        """One gradient step of Q(s, a) towards fixed targets (a PQN minibatch): half the mean
        squared error, the gradient clipped by ``max_grad_norm``; returns loss and mean Q."""
        q = self.q(self._tensor(frames), self._tensor(goal, torch.float32))
        q = q.gather(1, self._tensor(actions).unsqueeze(1)).squeeze(1)
        loss = 0.5 * ((q - self._tensor(targets, torch.float32)) ** 2).mean()
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.q.parameters(), self.config.max_grad_norm)
        self.optimizer.step()
        self.updates += 1
        return {"loss": float(loss.detach()), "q_mean": float(q.detach().mean())}

    def set_lr(self, lr: float) -> None:
        """Set the optimiser's learning rate (the trainer's schedule calls this)."""
        for group in self.optimizer.param_groups:
            group["lr"] = lr

    def sync_target(self) -> None:
        """Copy the online weights into the target network."""
        self.target.load_state_dict(self.q.state_dict())
