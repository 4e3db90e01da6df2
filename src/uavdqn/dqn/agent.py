"""The DQN learner: online and target Q-networks, epsilon-greedy acting, one gradient step.

Targets: ``y = R_n + discount * Q_target(s_n, a*)`` with ``a* = argmax_a Q_online(s_n, a)``
under Double DQN (van Hasselt et al.) or ``argmax_a Q_target`` otherwise; ``R_n`` and
``discount`` (gamma ** n, or 0 after a termination) come from the replay memory. Loss: Huber,
weighted by the prioritized-replay importance weights; Adam; gradient clipping by norm. With
``augment_shift > 0`` the sampled stacks are randomly shifted first (:mod:`uavdqn.dqn.augment`).

With ``policy_average > 0`` the agent also keeps an exponential moving average of the online
weights (as in weight averaging for deep RL, Nikishin et al. 2018): the online network keeps
acting and learning, and the average is the greedy policy that is evaluated and kept. Late in a
DQN run the greedy choice at a tight corner can flip between two evaluations; the average
moves more slowly than any one gradient step.
"""

from __future__ import annotations

import copy

import numpy as np
import torch
from torch.nn import functional

from uavdqn.dqn.augment import random_shift
from uavdqn.dqn.config import TrainConfig
from uavdqn.dqn.networks import QNetwork, bf16_is_fast
from uavdqn.dqn.replay import Batch
from uavdqn.runtime import apply_torch_threads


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


@torch.no_grad()
def clip_grad_norm(parameters, max_norm: float) -> torch.Tensor:
    """Scale the gradients so that their total 2-norm is at most ``max_norm``; returns the norm.

    The same arithmetic as ``torch.nn.utils.clip_grad_norm_`` (the same norm, the same scale
    factor, tested bit for bit), but the per-tensor norms are taken in one call and the
    gradients are left alone when they are already within the bound, where torch multiplies
    every one by 1.0: on a CPU, where torch does not fuse these, about 3% of a gradient step.
    """
    grads = [p.grad for p in parameters if p.grad is not None]
    if not grads:
        return torch.tensor(0.0)
    total = torch.linalg.vector_norm(torch.stack(torch._foreach_norm(grads, 2.0)), 2.0)
    coef = max_norm / (total + 1e-6)
    if coef < 1.0:
        torch._foreach_mul_(grads, coef)
    return total


@torch.no_grad()
def _lerp_towards(dst: torch.nn.Module, src: torch.nn.Module, rate: float) -> None:
    """``dst <- dst + rate * (src - dst)`` for every parameter, in one fused call."""
    torch._foreach_lerp_(list(dst.parameters()), list(src.parameters()), rate)


class DQNAgent:
    """Online/target networks and their optimiser."""

    def __init__(self, config: TrainConfig, n_actions: int, frame: tuple[int, int],
                 goal_dim: int = 0, device: str = "cpu") -> None:
        apply_torch_threads()  # torch is usually imported after the package set its threads
        self.config = config
        self.n_actions = n_actions
        self.device = torch.device(device)
        bf16 = config.bf16_convs == "on" or (config.bf16_convs == "auto"
                                             and bf16_is_fast(self.device))
        self.q = QNetwork(n_actions, config.frame_stack, frame, goal_dim, config.dueling,
                          config.hidden, bf16_convs=bf16).to(self.device)
        self.target = copy.deepcopy(self.q)
        self.target.requires_grad_(False)
        self.averaged: QNetwork | None = None
        if config.policy_average > 0:
            self.averaged = copy.deepcopy(self.q)
            self.averaged.requires_grad_(False)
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

    def judged_q_values(self, frames: np.ndarray, goal: np.ndarray | None = None) -> np.ndarray:
        """Q-values (N, A) of the judged network: the weight average when the config keeps
        one (``policy_average > 0``), otherwise the online network."""
        return self._forward(self.averaged if self.averaged is not None else self.q, frames,
                             goal)

    def act(self, frames: np.ndarray, goal: np.ndarray | None, epsilon: float,
            rng: np.random.Generator) -> np.ndarray:
        """Epsilon-greedy actions for N states in one forward pass."""
        greedy = self.q_values(frames, goal).argmax(axis=1)
        explore = rng.random(len(greedy)) < epsilon
        return np.where(explore, rng.integers(0, self.n_actions, len(greedy)), greedy)

    def learn(self, batch: Batch) -> dict[str, float | np.ndarray]:
        """One gradient step on a replay batch; returns loss, mean Q and the TD errors."""
        cfg = self.config
        obs = random_shift(self._tensor(batch.obs), cfg.augment_shift)
        next_obs = random_shift(self._tensor(batch.next_obs), cfg.augment_shift)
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
        clip_grad_norm(self.q.parameters(), cfg.max_grad_norm)
        self.optimizer.step()
        self.updates += 1
        if cfg.tau < 1.0:
            self.soft_update(cfg.tau)
        if self.averaged is not None:
            _lerp_towards(self.averaged, self.q, cfg.policy_average)
        return {"loss": float(loss.detach()), "q_mean": float(q.detach().mean()),
                "td_error": td.detach().cpu().numpy()}

    def set_lr(self, lr: float) -> None:
        """Set the optimiser's learning rate (the trainer's schedule calls this)."""
        for group in self.optimizer.param_groups:
            group["lr"] = lr

    def soft_update(self, tau: float) -> None:
        """Polyak-average the target towards the online network (tau = 1 copies)."""
        _lerp_towards(self.target, self.q, tau)

    def sync_target(self) -> None:
        """Copy the online weights into the target network."""
        self.target.load_state_dict(self.q.state_dict())


class FrameStacker:
    """The acting side's frame stacks (N, stack, H, W), padded with the first frame at reset.

    Stored channels-last like the replay memory's stacks
    (:func:`uavdqn.dqn.replay.stack_frames`): ``frames`` is a (N, stack, H, W) view of a
    (N, H, W, stack) array.
    """

    def __init__(self, num_envs: int, stack: int, frame: tuple[int, int]) -> None:
        self.frames = np.zeros((num_envs, *frame, stack), dtype=np.uint8).transpose(0, 3, 1, 2)

    def reset(self, envs: np.ndarray, frames: np.ndarray) -> None:
        """Fill the stacks of ``envs`` with their first frame."""
        self.frames[envs] = frames[:, None]

    def push(self, envs: np.ndarray, frames: np.ndarray) -> None:
        """Append the newest frame of ``envs``."""
        self.frames[envs, :-1] = self.frames[envs, 1:]
        self.frames[envs, -1] = frames
