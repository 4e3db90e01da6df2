"""Sensor realism: each error does what docs/design.md says, the preset sets what applies, the
defaults draw nothing, and a batch still equals single envs seeded alike."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from uavdqn.envs.sensors import FIELD
from uavdqn.sim import Action


def _depth_pair(**noise):
    kwargs = dict(observation="depth", width=32, height=32)
    clean = gym.make("uavdqn/PaperCity-v0", **kwargs)
    noisy = gym.make("uavdqn/PaperCity-v0", **kwargs, **noise)
    return clean.reset(seed=3)[0][..., 0], noisy.reset(seed=3)[0][..., 0]


def test_depth_noise_is_relative_and_dropout_reads_as_the_far_plane():
    clean, noisy = _depth_pair(depth_noise=0.1)
    near = clean < 100
    ratio = noisy[near] / clean[near] - 1.0
    assert abs(ratio.std() - 0.1) < 0.02 and abs(ratio.mean()) < 0.02
    clean, holes = _depth_pair(pixel_dropout=0.2)
    far = gym.make("uavdqn/PaperCity-v0").unwrapped._task.renderer.camera.far
    dropped = (holes == far) & (clean < far)
    assert 0.15 < dropped.sum() / (clean < far).sum() < 0.25
    np.testing.assert_array_equal(holes[~dropped], clean[~dropped])


def test_gps_error_moves_the_goal_vector_and_odometry_drifts_with_distance():
    kwargs = dict(trail=[4], max_steps=100)
    exact = gym.make("uavdqn/RandomCity-v0", **kwargs)
    gps = gym.make("uavdqn/RandomCity-v0", **kwargs, gps_noise_std=2.0)
    drift = gym.make("uavdqn/RandomCity-v0", **kwargs, odometry_drift=0.2)
    a, b, c = (e.reset(seed=8)[0]["goal"] for e in (exact, gps, drift))
    assert 0.0 < abs(a[0] - b[0]) < 10.0       # the distance from the estimate
    np.testing.assert_array_equal(a, c)      # odometry starts exact
    for _ in range(6):
        a = exact.step(int(Action.HOVER))[0]["goal"]
        c = drift.step(int(Action.HOVER))[0]["goal"]
    np.testing.assert_array_equal(a, c)      # no distance flown, no drift
    for _ in range(3):
        a = exact.step(int(Action.FORWARD))[0]["goal"]
        c = drift.step(int(Action.FORWARD))[0]["goal"]
    assert not np.allclose(a[4:], c[4:]) and np.array_equal(a[:4], c[:4])


def test_the_field_preset_sets_what_applies_and_explicit_values_win():
    env = gym.make("uavdqn/RandomCity-v0", realism="field", trail=[8], goal_velocity=True,
                   observation="inverse_depth", gps_noise_std=0.5)
    cfg = env.unwrapped.config
    assert {k: getattr(cfg, k) for k in FIELD} == {**FIELD, "gps_noise_std": 0.5}
    gray = gym.make("uavdqn/PaperCity-v0", realism="field").unwrapped.config
    assert all(getattr(gray, k) == 0 for k in FIELD)  # a gray camera, no goal vector
    with pytest.raises(ValueError, match="depth_noise needs a depth observation"):
        gym.make("uavdqn/PaperCity-v0", depth_noise=0.1)
    with pytest.raises(ValueError, match="velocity_noise_std needs goal_velocity=True"):
        gym.make("uavdqn/RandomCity-v0", velocity_noise_std=0.1)


def test_ideal_sensors_draw_nothing_and_a_noisy_batch_equals_single_envs():
    plain = gym.make("uavdqn/RandomCity-v0").reset(seed=4)[0]
    ideal = gym.make("uavdqn/RandomCity-v0", realism="ideal").reset(seed=4)[0]
    np.testing.assert_array_equal(plain["image"], ideal["image"])
    kwargs = dict(realism="field", observation="inverse_depth", trail=[2], goal_velocity=True,
                  dynamics="quadrotor", wind_gust_std=1.0, width=24, height=24)
    vec = gym.make_vec("uavdqn/RandomCity-v0", num_envs=2, **kwargs)
    singles = [gym.make("uavdqn/RandomCity-v0", **kwargs) for _ in range(2)]
    vo, _ = vec.reset(seed=11)
    for i, e in enumerate(singles):
        o, _ = e.reset(seed=11 + i)
        np.testing.assert_array_equal(vo["image"][i], o["image"])
    for _ in range(5):
        vo, _, vt, _, _ = vec.step(np.array([1, 0]))
        for i, e in enumerate(singles):
            o, *_ = e.step([1, 0][i])
            np.testing.assert_array_equal(vo["image"][i], o["image"])
            np.testing.assert_array_equal(vo["goal"][i], o["goal"])
        if vt.any():
            break
