"""A CleanRL-style single-file DQN that learns ``uavdqn/TinyCity-v0``.

It follows CleanRL's ``dqn_atari.py`` (a dataclass of arguments, the algorithm top to bottom,
a Nature-DQN network, a target network, epsilon-greedy over a linear schedule) and shows what
our env needs around it:

- **Frames**: the env gives (H, W, 1) uint8 images; ``ReshapeObservation`` drops the channel
  so ``FrameStackObservation`` stacks (4, H, W), the layout Atari pipelines expect. 42x42
  frames (``width=42, height=42``) learn 5-6x faster per gradient step on a CPU than 84x84.
- **Episode length**: ``max_episode_steps=60`` (the tiny city's route takes about 12 steps);
  with the default 100, early episodes spend most of their steps hovering.
- **Several UAVs**: ``gymnasium.make_vec`` of our id is the native batched env (one render
  call for all), here 8 UAVs, with Gymnasium's NEXT_STEP autoreset: the step after an
  episode ends is a reset and is not stored.
- **Settings** that differ from CleanRL's Atari defaults because the task is tiny: learning
  rate 5e-4, target network every 1,000 steps, exploration over the first 40% of training,
  20,000 steps in all, learning from step 1,000.

- **What it takes: a Huber loss, and 3-step returns to make it reliable.** CleanRL's
  ``dqn_atari.py`` regresses 1-step targets with a mean squared error. On this env, whose
  rewards are Table 1's (+1, -2, -20, +20), that never learned the tiny city in 20,000
  steps. Measured with
  ``python examples/cleanrl_dqn_tinycity.py --loss L --n-step N --seed S``, greedy success
  over 20 episodes after 20,000 steps, seeds 1, 2 and 3:

  ======================  ===================
  loss, returns           greedy success
  ======================  ===================
  MSE, 1-step (CleanRL)   0% (seed 1; also 0% after 60,000)
  MSE, 3-step             0%, 0%, 0%
  Huber, 1-step           0%, 100%, 0%
  Huber, 3-step (default) 100%, 100%, 100%
  ======================  ===================

  Our reading, not measured further: the -20 collision and +20 arrival give squared errors
  that swamp the +1/-2 shaping under MSE, while Huber bounds each gradient; and the +20 has
  to be carried back about 12 steps to the start, which 3-step returns do in about 4
  bootstraps instead of 12.

- **Judged from jittered starts.** The tiny city has one start, so 20 greedy episodes from it
  are one trajectory repeated. Every episode, in training and in the judged ones, starts
  within 1 m and 15 degrees of it (``--start-jitter``, ``--yaw-jitter-deg``). With the
  defaults: 100%, 70%, 70% greedy success over 20 episodes on seeds 1, 2 and 3
  (``UAVDQN_THREADS=1``; the table above was measured without jitter). Trained from the
  fixed start alone, the same network scored 40% from jittered starts (one seed, measured
  when the jitter was added).

Run ``python examples/cleanrl_dqn_tinycity.py`` (about 45 s on 2 cores, 100 s on one); it
prints the greedy success rate on 20 episodes at the end. ``tests/test_cleanrl_example.py``
runs it.
"""

from __future__ import annotations

import argparse
import dataclasses
import random
import time
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
import torch.nn.functional as F  # noqa: N812
from torch import nn

import uavdqn


@dataclass
class Args:
    seed: int = 1
    """seed of the experiment"""
    total_timesteps: int = 20_000
    """total env steps (over all UAVs)"""
    num_envs: int = 8
    """UAVs in the native batched env"""
    learning_rate: float = 5e-4
    """Adam's learning rate"""
    buffer_size: int = 20_000
    """replay memory size"""
    gamma: float = 0.97
    """discount factor"""
    target_network_frequency: int = 1_000
    """env steps between target-network copies"""
    batch_size: int = 32
    """transitions per gradient step"""
    start_e: float = 1.0
    """initial exploration rate"""
    end_e: float = 0.05
    """final exploration rate"""
    exploration_fraction: float = 0.4
    """fraction of total_timesteps over which epsilon decays"""
    learning_starts: int = 1_000
    """env steps before learning"""
    train_frequency: int = 4
    """env steps between gradient steps"""
    n_step: int = 3
    """steps of reward summed before bootstrapping (CleanRL's dqn_atari: 1)"""
    loss: str = "huber"
    """'huber' (smooth L1, the Nature DQN paper's error clipping) or 'mse' (CleanRL's
    dqn_atari)"""
    start_jitter: float = 1.0
    """metres of random start offset, in training and in the judged episodes (0: the tiny
    city's one fixed start, whose greedy episodes are one trajectory repeated)"""
    yaw_jitter_deg: float = 15.0
    """degrees of random start heading, in training and in the judged episodes"""


def make_envs(num_envs: int, args: Args) -> gym.vector.VectorEnv:
    """The native batched env, frames reshaped and stacked for an Atari-style network."""
    envs = gym.make_vec("uavdqn/TinyCity-v0", num_envs=num_envs, width=42, height=42,
                        max_steps=60, start_jitter=args.start_jitter,
                        yaw_jitter_deg=args.yaw_jitter_deg)
    return gym.wrappers.vector.ReshapeObservation(envs, (42, 42))


class QNetwork(nn.Module):
    """Nature DQN for 4 stacked 42x42 frames."""

    def __init__(self, n_actions: int) -> None:
        super().__init__()
        self.network = nn.Sequential(
            nn.Conv2d(4, 32, 8, stride=4), nn.ReLU(), nn.Conv2d(32, 64, 4, stride=2), nn.ReLU(),
            nn.Conv2d(64, 64, 3, stride=1), nn.ReLU(), nn.Flatten(), nn.Linear(64, 512),
            nn.ReLU(), nn.Linear(512, n_actions))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.network(x / 255.0)


def linear_schedule(start_e: float, end_e: float, duration: float, t: int) -> float:
    slope = (end_e - start_e) / duration
    return max(slope * t + start_e, end_e)


def stack(frames: np.ndarray, new: np.ndarray, reset: np.ndarray) -> np.ndarray:
    """Push the newest frame; a sub-env that was just reset starts a stack of its first."""
    frames = np.concatenate([frames[:, 1:], new[:, None]], axis=1)
    frames[reset] = new[reset][:, None]
    return frames


def main(args: Args) -> float:
    """Train, then return the greedy success rate on 20 episodes."""
    random.seed(args.seed)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    uavdqn.configure_threads()
    envs = make_envs(args.num_envs, args)
    n_actions = int(envs.single_action_space.n)
    q_network = QNetwork(n_actions)
    optimizer = torch.optim.Adam(q_network.parameters(), lr=args.learning_rate)
    target_network = QNetwork(n_actions)
    target_network.load_state_dict(q_network.state_dict())
    n = args.num_envs
    obs_buf = np.zeros((args.buffer_size, 4, 42, 42), np.uint8)
    next_buf = np.zeros_like(obs_buf)
    act_buf = np.zeros(args.buffer_size, np.int64)
    rew_buf = np.zeros(args.buffer_size, np.float32)
    done_buf = np.zeros(args.buffer_size, np.float32)
    disc_buf = np.zeros(args.buffer_size, np.float32)  # gamma ** (steps to the bootstrap)
    size = pos = 0

    obs, _ = envs.reset(seed=args.seed)
    frames = np.repeat(obs[:, None], 4, axis=1)
    resetting = np.zeros(n, dtype=bool)
    pending: list[list] = [[] for _ in range(n)]  # each UAV's last n_step transitions

    def store(first: list, rewards_ahead: float, last_next: np.ndarray, done: float,
              steps: int) -> None:
        """One n-step transition: the first frames and action, the discounted reward sum, the
        frames ``steps`` later, and whether the episode ended on the way."""
        nonlocal pos, size
        obs_buf[pos], act_buf[pos] = first[0], first[1]
        rew_buf[pos], next_buf[pos], done_buf[pos] = rewards_ahead, last_next, done
        disc_buf[pos] = args.gamma ** steps
        pos, size = (pos + 1) % args.buffer_size, min(size + 1, args.buffer_size)

    def flush(queue: list, done: float) -> None:
        """Store the oldest pending transition of a queue as an n-step one."""
        ret = sum(args.gamma ** k * q[2] for k, q in enumerate(queue))
        store(queue[0], ret, queue[-1][3], done, len(queue))
        queue.pop(0)
    start_time = time.time()
    global_step = 0
    while global_step < args.total_timesteps:
        epsilon = linear_schedule(args.start_e, args.end_e,
                                  args.exploration_fraction * args.total_timesteps, global_step)
        if random.random() < epsilon:
            actions = np.random.randint(0, n_actions, n)
        else:
            with torch.no_grad():
                actions = q_network(torch.as_tensor(frames)).argmax(1).numpy()
        next_obs, rewards, terminations, truncations, _ = envs.step(actions)
        next_frames = stack(frames, next_obs, resetting)
        for i in np.flatnonzero(~resetting):  # an autoreset step is no transition
            queue = pending[i]
            queue.append((frames[i], actions[i], float(rewards[i]), next_frames[i]))
            if terminations[i] or truncations[i]:  # the episode's last transitions, shorter
                while queue:
                    flush(queue, float(terminations[i]))
            elif len(queue) == args.n_step:
                flush(queue, 0.0)
            global_step += 1
            if global_step > args.learning_starts and global_step % args.train_frequency == 0:
                idx = np.random.randint(0, size, args.batch_size)
                with torch.no_grad():
                    target_max = target_network(torch.as_tensor(next_buf[idx])).max(1).values
                    td_target = torch.as_tensor(rew_buf[idx]) + torch.as_tensor(
                        disc_buf[idx]) * target_max * (1 - torch.as_tensor(done_buf[idx]))
                old_val = q_network(torch.as_tensor(obs_buf[idx])).gather(
                    1, torch.as_tensor(act_buf[idx])[:, None]).squeeze(1)
                loss = (F.mse_loss(td_target, old_val) if args.loss == "mse"
                        else F.smooth_l1_loss(old_val, td_target))
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
            if global_step % args.target_network_frequency == 0:
                target_network.load_state_dict(q_network.state_dict())
        frames, resetting = next_frames, terminations | truncations
    print(f"trained {global_step:,} steps in {time.time() - start_time:.0f} s")

    # greedy evaluation on 20 fresh episodes, each from its own jittered start
    eval_envs = make_envs(4, args)
    obs, _ = eval_envs.reset(seed=54_321)
    frames = np.repeat(obs[:, None], 4, axis=1)
    resetting = np.zeros(4, dtype=bool)
    outcomes: list[bool] = []
    while len(outcomes) < 20:
        with torch.no_grad():
            actions = q_network(torch.as_tensor(frames)).argmax(1).numpy()
        obs, rewards, terminations, truncations, info = eval_envs.step(actions)
        ended = (terminations | truncations) & ~resetting
        outcomes += [bool(terminations[i] and info["event"][i] == "destination")
                     for i in np.flatnonzero(ended)]
        frames, resetting = stack(frames, obs, resetting), terminations | truncations
    success = float(np.mean(outcomes[:20]))
    print(f"greedy success over 20 episodes: {success:.0%}")
    return success


def parse_args(argv: list[str] | None = None) -> Args:
    """``--field value`` for every field of :class:`Args` (CleanRL uses tyro for this)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for f in dataclasses.fields(Args):
        default = getattr(Args, f.name)
        parser.add_argument(f"--{f.name.replace('_', '-')}", type=type(default), default=default)
    return Args(**vars(parser.parse_args(argv)))


if __name__ == "__main__":
    main(parse_args())
