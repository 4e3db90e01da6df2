"""uavdqn.load_pilot: a pilot flies raw env observations in four lines, flies them as the
evaluation does, batched as single, and under Stable-Baselines3's evaluate_policy."""

from __future__ import annotations

import numpy as np
import pytest

import uavdqn
from uavdqn.dqn.loading import greedy_policy
from uavdqn.evaluation.metrics import evaluate


@pytest.fixture(scope="module")
def pilot():
    return uavdqn.load_pilot("pretrained:random-city")


def _fly(pilot, env, seed):
    obs, info = env.reset(seed=seed)
    pilot.reset()
    actions = []
    while True:
        action = pilot.act(obs)
        actions.append(action)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return info, actions


def test_four_lines_fly_the_shipped_pilot_as_the_evaluation_does(pilot):
    env = pilot.make_env()
    assert env.unwrapped.config.observation == "inverse_depth"  # its own sensors
    info, actions = _fly(pilot, env, 20_000)
    result = evaluate(greedy_policy(pilot.agent), pilot.env_id, episodes=1, num_envs=1,
                      seed=20_000, frame_stack=pilot.config.frame_stack,
                      env_kwargs=pilot.env_kwargs)
    assert result.outcomes == [info["event"]] and result.mean_steps == len(actions)


def test_a_batch_is_flown_as_single_envs_and_on_another_env_id(pilot):
    envs = pilot.make_env(num_envs=2)
    obs, _ = envs.reset(seed=7)
    pilot.reset()
    batch = pilot.act(obs)
    assert batch.shape == (2,)
    single = pilot.make_env()
    for i in range(2):
        o, _ = single.reset(seed=7 + i)
        pilot.reset()
        assert pilot.act(o) == batch[i]
    paper = pilot.make_env("uavdqn/PaperCity-v0")
    assert paper.unwrapped.config.city == "paper"
    assert paper.unwrapped.config.lens.projection == "cylindrical"


def test_sb3_evaluate_policy_runs_it_and_bad_observations_are_named(pilot):
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([lambda: Monitor(pilot.make_env(max_steps=40))])
    mean, _ = evaluate_policy(pilot, venv, n_eval_episodes=2, warn=False)
    assert np.isfinite(mean)
    with pytest.raises(ValueError, match=r"make the env with pilot\.make_env"):
        pilot.act(np.zeros((84, 84, 3), np.uint8))
    with pytest.raises(ValueError, match="needs the goal vector"):
        pilot.act(np.zeros((42, 42, 1), np.uint8))
