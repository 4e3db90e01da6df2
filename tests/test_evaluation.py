"""Greedy evaluation summaries: rates add up and each collision is blamed on its action."""

from __future__ import annotations

import numpy as np

from uavdqn.evaluation.metrics import evaluate
from uavdqn.sim.actions import ACTION_NAMES, Action


def test_collisions_are_counted_by_the_action_that_led_into_them():
    def forward(frames, goal):
        return np.full(len(frames), Action.FORWARD)

    # the tiny city's straight line is blocked: flying straight on always hits the building
    result = evaluate(forward, "uavdqn/TinyCity-v0", episodes=4, num_envs=2)
    assert result.failure_rate == 1.0
    assert result.collision_actions == {"forward": 4}

    rng = np.random.default_rng(0)

    def random(frames, goal):
        return rng.integers(0, len(ACTION_NAMES), len(frames))

    result = evaluate(random, "uavdqn/TinyCity-v0", episodes=12, num_envs=3,
                      env_kwargs={"max_steps": 60})
    failures = round(result.failure_rate * result.episodes)
    assert sum(result.collision_actions.values()) == sum(result.collided_with.values()) \
        == failures
    assert set(result.collision_actions) <= set(ACTION_NAMES)
    total = result.success_rate + result.failure_rate + result.timeout_rate
    assert abs(total - 1) < 1e-9
