"""The paper's action control module: nine discrete actions in the UAV's body frame.

Index -> meaning (a contract, docs/design.md): 0 hover ("stopped"), 1 forward, 2 backward, 3 left,
4 right, 5 up, 6 down, 7 yaw clockwise (seen from above), 8 yaw counter-clockwise.

Yaw 0 faces +x and grows counter-clockwise seen from above, so "left" is +90 degrees from the
heading and "yaw clockwise" decreases the yaw.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class Action(IntEnum):
    """The nine actions, in contract order."""

    HOVER = 0
    FORWARD = 1
    BACKWARD = 2
    LEFT = 3
    RIGHT = 4
    UP = 5
    DOWN = 6
    YAW_CW = 7
    YAW_CCW = 8


NUM_ACTIONS = len(Action)
ACTION_NAMES = tuple(a.name.lower() for a in Action)

#: Body-frame unit direction of each action: (forward, left, up) components.
BODY_DIRECTIONS = np.array(
    [[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1],
     [0, 0, 0], [0, 0, 0]],
    dtype=np.float64,
)
#: Yaw change of each action in units of the yaw step (+1 counter-clockwise).
YAW_SIGN = np.array([0, 0, 0, 0, 0, 0, 0, -1, 1], dtype=np.float64)


def world_directions(actions: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """World-frame unit translation (N, 3) of each action given each UAV's yaw (rad)."""
    body = BODY_DIRECTIONS[actions]
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.empty_like(body)
    out[:, 0] = c * body[:, 0] - s * body[:, 1]
    out[:, 1] = s * body[:, 0] + c * body[:, 1]
    out[:, 2] = body[:, 2]
    return out
