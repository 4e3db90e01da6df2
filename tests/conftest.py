"""Shared fixtures: compile (or load from cache) the Numba kernels once per test session."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

import uavdqn  # noqa: F401  (registers envs, sets threads)
from uavdqn import City

settings.register_profile("uavdqn", deadline=None, max_examples=40,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("uavdqn")


@pytest.fixture(scope="session", autouse=True)
def warm_kernels():
    """Run each kernel once so compilation is not charged to whichever test comes first."""
    import gymnasium as gym

    env = gym.make("uavdqn/TinyCity-v0")
    env.reset(seed=0)
    env.step(1)
    env.close()


@pytest.fixture
def tiny() -> City:
    """The shipped tiny city."""
    return City.preset("tiny")


@pytest.fixture
def paper() -> City:
    """The shipped paper city."""
    return City.preset("paper")


@pytest.fixture
def rng() -> np.random.Generator:
    """A fixed random generator."""
    return np.random.default_rng(1234)
