"""Why the learner keeps the online network's two forward passes apart: a timed comparison.

Double DQN runs the online network on the batch's states (with gradients) and on its next
states (without). Fusing them, one forward pass over both halves with the next half detached,
saves a call, but the backward pass then runs through both halves. This times one gradient
step of the shipped unseen-city network (``configs/random-city.yaml``, batch 64) both ways,
alternating, on one torch thread, and prints the medians and the median per-pair ratio.

Usage: python benchmarks/fused_forward.py [--batch 64] [--repeats 6] [--steps 30]
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch
from torch.nn import functional

from gpu_speed import shipped_learner  # this folder's network and batch
from uavdqn.dqn.agent import double_dqn_targets
from uavdqn.runtime import configure_threads


def main() -> None:
    """Time the separate and the fused gradient step, alternating."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=6)
    parser.add_argument("--steps", type=int, default=30)
    args = parser.parse_args()
    configure_threads(1)
    agent, batch = shipped_learner("cpu", args.batch)
    n = args.batch
    obs, next_obs = torch.as_tensor(batch.obs), torch.as_tensor(batch.next_obs)
    goal, next_goal = torch.as_tensor(batch.goal), torch.as_tensor(batch.next_goal)
    action, reward = torch.as_tensor(batch.action), torch.as_tensor(batch.reward)
    discount = torch.as_tensor(batch.discount)

    def step(fused: bool) -> None:
        with torch.no_grad():
            q_target_next = agent.target(next_obs, next_goal)
        if fused:
            both = agent.q(torch.cat([obs, next_obs]), torch.cat([goal, next_goal]))
            q_all, q_online_next = both[:n], both[n:].detach()
        else:
            with torch.no_grad():
                q_online_next = agent.q(next_obs, next_goal)
            q_all = agent.q(obs, goal)
        y = double_dqn_targets(q_online_next, q_target_next, reward, discount, True)
        q = q_all.gather(1, action.unsqueeze(1)).squeeze(1)
        loss = functional.smooth_l1_loss(q, y)
        agent.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        agent.optimizer.step()

    for fused in (False, True):
        for _ in range(5):
            step(fused)
    ms: dict[bool, list[float]] = {False: [], True: []}
    for r in range(args.repeats):
        for fused in ((False, True) if r % 2 == 0 else (True, False)):
            start = time.perf_counter()
            for _ in range(args.steps):
                step(fused)
            ms[fused].append((time.perf_counter() - start) / args.steps * 1e3)
    ratio = statistics.median([b / a for a, b in zip(ms[False], ms[True])])
    print(f"batch {n}, one thread: separate {statistics.median(ms[False]):.1f} ms, fused "
          f"{statistics.median(ms[True]):.1f} ms per gradient step; fused / separate "
          f"{ratio:.2f}x")


if __name__ == "__main__":
    main()
