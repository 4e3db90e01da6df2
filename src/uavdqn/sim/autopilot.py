"""A planner-driven pilot that flies the nine actions along the shortest path.

At each step it looks one action ahead: for each translation it sweeps the UAV along the move
(collisions are exact) and scores the end point by the planner's cost-to-go field (Dijkstra
from the destination over the inflated occupancy grid). It takes the best move if that is
forward, up or down; if the best move is sideways or backwards it turns towards it instead, so
the camera faces the direction of flight as in the paper's videos. Recently visited points are
penalised so it cannot dither between places, and it cannot dither in yaw either: a turn that
would undo the previous turn is replaced by the sideways move itself. Where every move's end
point lies inside the field's safety margin (a tight gap between trees), the moves are scored
by a field without the margin. It is a baseline and a demo, not a learner.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from uavdqn.sim.actions import Action, world_directions
from uavdqn.sim.config import FlightConfig
from uavdqn.world.city import City
from uavdqn.world.planner import cost_to_go
from uavdqn.world.scene import SceneBatch
from uavdqn.world.sweep import sweep

_MOVES = np.array([Action.FORWARD, Action.BACKWARD, Action.LEFT, Action.RIGHT, Action.UP,
                   Action.DOWN])
_TURN_FOR = {Action.LEFT: Action.YAW_CCW, Action.RIGHT: Action.YAW_CW,
             Action.BACKWARD: Action.YAW_CCW}
_UNDOES = {Action.YAW_CW: int(Action.YAW_CCW), Action.YAW_CCW: int(Action.YAW_CW)}


class Autopilot:
    """Greedy descent of the planner's cost-to-go with the nine discrete actions.

    Args:
        city: the city to fly (its destination is the goal).
        flight: the UAV's flight configuration (step lengths, radius).
        margin: extra clearance (m) the cost field keeps from obstacles.
        resolution: voxel size of the cost field (m).
    """

    def __init__(self, city: City, flight: FlightConfig | None = None, margin: float = 0.5,
                 resolution: float = 2.0) -> None:
        self.flight = flight or FlightConfig()
        self.city, self.resolution = city, resolution
        self.field = cost_to_go(city, self.flight.radius + margin, resolution)
        self.scene = SceneBatch.from_city(city)
        self.history: deque[np.ndarray] = deque(maxlen=24)
        self.last_action = int(Action.HOVER)

    def reset(self) -> None:
        """Forget the visited points and the last action (call at the start of an episode)."""
        self.history.clear()
        self.last_action = int(Action.HOVER)

    def act(self, position: np.ndarray, yaw: float) -> int:
        """The action to take from ``position`` with heading ``yaw`` (radians)."""
        position = np.asarray(position, dtype=np.float64)
        self.history.append(position.copy())
        step = np.where(np.isin(_MOVES, [Action.UP, Action.DOWN]),
                        self.flight.climb_speed, self.flight.speed) * self.flight.control_period
        dirs = world_directions(_MOVES, np.full(len(_MOVES), yaw))
        targets = position + dirs * step[:, None]
        frac, _, _ = sweep(self.scene, np.repeat(position[None], len(_MOVES), 0), targets,
                           self.flight.radius)
        score = self.field(targets)
        if not np.isfinite(score[frac >= 1.0]).any():
            # every free move ends inside the margin: score them without it
            score = cost_to_go(self.city, self.flight.radius, self.resolution)(targets)
        score[frac < 1.0] = np.inf
        visited = np.array(self.history)
        near = np.linalg.norm(targets[:, None, :] - visited[None], axis=2).min(axis=1) < 1.0
        score = score + 5.0 * near
        if not np.isfinite(score).any():
            self.last_action = int(Action.HOVER)
            return self.last_action
        best = Action(int(_MOVES[int(np.argmin(score))]))
        action = _TURN_FOR.get(best, best)
        if _UNDOES.get(action) == self.last_action:
            action = best  # turning back would undo the last turn: move sideways instead
        self.last_action = int(action)
        return self.last_action
