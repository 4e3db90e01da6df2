"""The paper's reward table (Table 1) applied to a batch of steps."""

from __future__ import annotations

import numpy as np

from uavdqn.sim.config import RewardConfig

#: Event codes of a step and their names (the ``event`` step-info key).
EVENT_CLOSER, EVENT_FARTHER, EVENT_IDLE, EVENT_COLLISION, EVENT_DESTINATION = range(5)
EVENT_NAMES = ("closer", "farther", "idle", "collision", "destination")


def classify_steps(d_before: np.ndarray, d_after: np.ndarray, collided: np.ndarray,
                   arrived: np.ndarray, tolerance: float) -> np.ndarray:
    """Event code of each step. Reaching the destination wins over a later collision in the
    same step (the caller only counts an arrival before the contact point)."""
    delta = d_after - d_before
    events = np.full(len(delta), EVENT_IDLE, dtype=np.int64)
    events[delta < -tolerance] = EVENT_CLOSER
    events[delta > tolerance] = EVENT_FARTHER
    events[collided] = EVENT_COLLISION
    events[arrived] = EVENT_DESTINATION
    return events


def rewards_for(events: np.ndarray, config: RewardConfig, d_before: np.ndarray,
                d_after: np.ndarray, step_length: float) -> np.ndarray:
    """Reward of each step under ``config``, from its event code and its distance to the
    destination before and after (m); ``step_length`` (m) is the unit of ``difference``
    shaping."""
    table = np.array([config.closer, config.farther, config.idle, config.collision,
                      config.destination], dtype=np.float64)
    rewards = table[events]
    if config.shaping == "difference":
        moved = (events == EVENT_CLOSER) | (events == EVENT_FARTHER)
        gained = (d_before - d_after) / step_length
        rewards = np.where(moved, config.closer * gained, rewards)
    return rewards
