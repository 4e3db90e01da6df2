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


def test_episode_statistics_reach_sb3_as_monitor_writes_them():
    """Each finished episode carries ``info["episode"]`` (return, length, time), so SB3 logs
    ``ep_rew_mean`` and ``evaluate_policy`` counts episodes without a warning."""
    import warnings

    from stable_baselines3.common.evaluation import evaluate_policy

    venv = uavdqn.make_sb3_vec_env("uavdqn/TinyCity-v0", 2, **OPTIONS)
    venv.seed(0)
    venv.reset()
    total, length, ends = np.zeros(2), np.zeros(2, dtype=int), 0
    for _ in range(OPTIONS["max_steps"]):
        _, rewards, dones, infos = venv.step(np.array([0, 1]))  # hover; fly forward
        total += rewards
        length += 1
        for i in np.flatnonzero(dones):
            assert infos[i]["episode"]["r"] == total[i]
            assert infos[i]["episode"]["l"] == length[i]
            total[i], length[i], ends = 0.0, 0, ends + 1
        assert all("episode" not in infos[i] for i in np.flatnonzero(~dones))
    assert ends >= 2  # the hovering UAV times out, the forward one ends at least once
    model = PPO("CnnPolicy", VecFrameStack(venv, 4), n_steps=16, batch_size=32, seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # "Evaluation environment is not wrapped with a Monitor"
        rewards, lengths = evaluate_policy(model, model.get_env(), n_eval_episodes=2,
                                           return_episode_rewards=True)
    assert len(rewards) == 2 and all(1 <= n <= OPTIONS["max_steps"] for n in lengths)


def test_render_mode_and_env_method_reach_the_native_env():
    from stable_baselines3.common.vec_env import VecVideoRecorder

    venv = uavdqn.make_sb3_vec_env("uavdqn/TinyCity-v0", 2, render_mode="rgb_array", **OPTIONS)
    assert venv.render_mode == "rgb_array"
    venv.reset()
    frames = venv.get_images()
    assert len(frames) == 2 and frames[0].ndim == 3 and frames[0].dtype == np.uint8
    assert venv.env_method("get_action_meanings")[0][:2] == ["hover", "forward"]
    VecVideoRecorder(venv, "unused", record_video_trigger=lambda step: False)  # accepts it
