"""Stable-Baselines3 on the native batched env (``uavdqn.make_sb3_vec_env``): SB3's own checks,
the same observations as the native env, SB3's autoreset layout, VecFrameStack, PPO and DQN."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from stable_baselines3 import DQN, PPO
from stable_baselines3.common.vec_env import VecFrameStack

import uavdqn

OPTIONS = {"width": 42, "height": 42, "max_steps": 20}


def test_observations_equal_the_native_envs_and_episodes_end_as_in_sb3():
    venv = uavdqn.make_sb3_vec_env("uavdqn/TinyCity-v0", 3, **OPTIONS)
    native = gym.make_vec("uavdqn/TinyCity-v0", num_envs=3, **OPTIONS)
    venv.seed(7)
    obs = venv.reset()
    ref, _ = native.reset(seed=7)
    np.testing.assert_array_equal(obs, ref)
    ends = 0
    for _ in range(45):
        obs, rewards, dones, infos = venv.step(np.zeros(3, dtype=np.int64))  # hover
        assert rewards.dtype == np.float32 and len(infos) == 3
        for i in np.flatnonzero(dones):
            ends += 1
            assert infos[i]["TimeLimit.truncated"] is True
            assert infos[i]["terminal_observation"].shape == obs[i].shape
            assert infos[i]["steps"] == OPTIONS["max_steps"]
            np.testing.assert_array_equal(obs[i], ref[i])  # reset to the same fixed start
    assert ends == 2 * 3  # hovering ends each episode at the step limit: twice in 45 steps


def test_vec_frame_stack_and_ppo_learn_on_the_native_batch():
    venv = VecFrameStack(uavdqn.make_sb3_vec_env("uavdqn/TinyCity-v0", 4, **OPTIONS), 4)
    assert venv.reset().shape == (4, 42, 42, 4)
    model = PPO("CnnPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0, verbose=0)
    model.learn(total_timesteps=256)
    assert model.num_timesteps == 256
    actions, _ = model.predict(venv.reset(), deterministic=True)
    assert actions.shape == (4,)


def test_dqn_trains_on_the_native_batch():
    venv = VecFrameStack(uavdqn.make_sb3_vec_env("uavdqn/TinyCity-v0", 2, **OPTIONS), 4)
    model = DQN("CnnPolicy", venv, buffer_size=500, learning_starts=64, batch_size=16,
                train_freq=4, seed=0, verbose=0)
    model.learn(total_timesteps=200)
    rewards = model.replay_buffer.rewards[:model.replay_buffer.size()]
    assert model.replay_buffer.size() >= 100
    assert set(np.unique(rewards)) <= {1.0, -2.0, -20.0, 20.0, 0.0}
