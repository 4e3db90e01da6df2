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

A quadrotor has momentum, so given the UAV's state (:meth:`FlightSim.snapshot`) the look-ahead
flies each candidate action through the flight model itself, from that state and in the wind
blowing now, and then two more control periods of hover: a move is allowed only if the UAV can
still brake to a stop after it without touching anything (with a margin for the gusts to come),
so it brakes before corners, and a hover that the wind would push into a wall is not safe
either. Backward moves stay turns: it never flies backward into what its camera cannot see.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from uavdqn.sim.actions import YAW_SIGN, Action, world_directions
from uavdqn.sim.config import FlightConfig
from uavdqn.sim.core import QuadrotorState
from uavdqn.sim.dynamics import set_point_velocity
from uavdqn.sim.quadrotor import fly_quadrotors
from uavdqn.world.city import City
from uavdqn.world.planner import cost_to_go
from uavdqn.world.scene import SceneBatch
from uavdqn.world.sweep import sweep, sweep_path

_MOVES = np.array([Action.FORWARD, Action.BACKWARD, Action.LEFT, Action.RIGHT, Action.UP,
                   Action.DOWN])
_TURN_FOR = {Action.LEFT: Action.YAW_CCW, Action.RIGHT: Action.YAW_CW,
             Action.BACKWARD: Action.YAW_CCW}
_UNDOES = {Action.YAW_CW: int(Action.YAW_CCW), Action.YAW_CCW: int(Action.YAW_CW)}
#: Candidates of the quadrotor look-ahead: the moves, then hover and the two turns.
_CANDIDATES = np.array([*_MOVES, Action.HOVER, Action.YAW_CW, Action.YAW_CCW])
#: Control periods of hover after a candidate in which the UAV must be able to stop.
BRAKE_PERIODS = 2
#: Extra clearance (m) the quadrotor look-ahead keeps for the gusts it cannot foresee: this
#: much, plus this much per m/s of the gusts' strength.
GUST_MARGIN, GUST_MARGIN_PER_STD = 0.3, 0.4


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
        self._nominal, self._gains = self.flight.airframe.row(), self.flight.controller.row()
        self.last_action = int(Action.HOVER)

    def reset(self) -> None:
        """Forget the visited points and the last action (call at the start of an episode)."""
        self.history.clear()
        self.last_action = int(Action.HOVER)

    def act(self, position: np.ndarray, yaw: float, state: QuadrotorState | None = None) -> int:
        """The action to take from ``position`` with heading ``yaw`` (radians); ``state``, the
        quadrotor's whole state, makes it plan through the flight model (module docstring)."""
        position = np.asarray(position, dtype=np.float64)
        self.history.append(position.copy())
        if state is not None and self.flight.dynamics == "quadrotor":
            return self._act_quadrotor(state, yaw)
        targets = self._intended(position, yaw)
        frac, _, _ = sweep(self.scene, np.repeat(position[None], len(_MOVES), 0), targets,
                           self.flight.radius)
        return self._choose(targets, frac >= 1.0, np.zeros(len(_MOVES), dtype=bool))

    def _intended(self, position: np.ndarray, yaw: float) -> np.ndarray:
        """Where each move of :data:`_MOVES` would take a UAV that stops dead after it: one
        step along its direction (the kinematic model's end points, which the cost-to-go
        scores)."""
        step = np.where(np.isin(_MOVES, [Action.UP, Action.DOWN]),
                        self.flight.climb_speed, self.flight.speed) * self.flight.control_period
        dirs = world_directions(_MOVES, np.full(len(_MOVES), yaw))
        return position + dirs * step[:, None]

    def _choose(self, targets: np.ndarray, safe: np.ndarray, arrives: np.ndarray,
                unsafe_turns: tuple[int, ...] = ()) -> int:
        """Pick among the moves (``targets`` of :data:`_MOVES`) by the cost-to-go of their end
        points, the safe ones only, turning instead of moving sideways or backwards unless that
        turn is one of ``unsafe_turns``."""
        if arrives.any():
            self.last_action = int(_MOVES[int(np.argmax(arrives))])
            return self.last_action
        score = self.field(targets)
        if not np.isfinite(score[safe]).any():
            # every free move ends inside the margin: score them without it
            score = cost_to_go(self.city, self.flight.radius, self.resolution)(targets)
        score[~safe] = np.inf
        visited = np.array(self.history)
        near = np.linalg.norm(targets[:, None, :] - visited[None], axis=2).min(axis=1) < 1.0
        score = score + 5.0 * near
        if not np.isfinite(score).any():
            self.last_action = int(Action.HOVER)
            return self.last_action
        best = Action(int(_MOVES[int(np.argmin(score))]))
        action = _TURN_FOR.get(best, best)
        if int(action) in unsafe_turns:
            action = best  # the turn would stop it where the wind or momentum carries it on
        if _UNDOES.get(action) == self.last_action:
            action = best  # turning back would undo the last turn: move sideways instead
        self.last_action = int(action)
        return self.last_action

    def _act_quadrotor(self, state: QuadrotorState, yaw: float) -> int:
        """One look-ahead through the flight model: each candidate, then braking (module
        docstring); the moves are scored by the cost-to-go where they lead (as in the kinematic
        case) among the safe ones, and hover or a turn is taken where no move is safe."""
        cfg = self.flight
        n, sub = len(_CANDIDATES), cfg.substeps
        periods = 1 + BRAKE_PERIODS
        arrays = [np.tile(a, (n, 1)) for a in (state.position, state.velocity, state.attitude,
                                                state.rates, state.rotor_speeds,
                                                state.integrator)]
        yaw_sp = np.full(n, state.yaw_setpoint)
        plant, wind = np.tile(state.plant, (n, 1)), np.tile(state.wind, (n, 1))
        paths = np.empty((n, periods * sub + 1, 3))
        path = np.empty((n, sub + 1, 3))
        for k in range(periods):
            actions = _CANDIDATES if k == 0 else np.full(n, int(Action.HOVER))
            v_cmd = set_point_velocity(actions, np.full(n, yaw), cfg)
            yaw_rate = YAW_SIGN[actions] * cfg.yaw_step / cfg.control_period
            fly_quadrotors(*arrays, yaw_sp, v_cmd, yaw_rate, wind, wind, plant, self._nominal,
                           self._gains, 1.0 / cfg.physics_hz, sub, path)
            paths[:, k * sub:(k + 1) * sub + 1] = path
        dest = np.tile(self.city.destination.position, (n, 1)).astype(np.float64)
        scene_of = np.zeros(n, dtype=np.int64)
        margin = GUST_MARGIN + GUST_MARGIN_PER_STD * cfg.wind_gust_std
        _, hit, _, _, _ = sweep_path(self.scene, paths, cfg.radius + margin, scene_of, dest)
        _, hit_plain, _, reach, _ = sweep_path(self.scene, paths, cfg.radius, scene_of, dest)
        first = paths[:, :sub + 1]
        _, hit1, _, _, nearest = sweep_path(self.scene, first, cfg.radius, scene_of, dest)
        arrives = (hit1 == 0) & (nearest <= self.city.destination.radius)
        moves = len(_MOVES)
        # the moves that keep the margin; where none does, those that keep the radius
        safe = hit == 0
        if not safe[:moves].any():
            safe[:moves] = hit_plain[:moves] == 0
        if safe[:moves].any() or arrives[:moves].any():
            unsafe = tuple(int(a) for a, ok in zip(_CANDIDATES[moves:], safe[moves:]) if not ok)
            return self._choose(self._intended(state.position, yaw), safe[:moves],
                                arrives[:moves], unsafe)
        # no move can stop in time: hover or turn, keeping the margin, else the radius, else
        # where the contact comes last
        stay = [k for k in range(moves, n) if hit[k] == 0] or \
            [k for k in range(moves, n) if hit_plain[k] == 0] or \
            [moves + int(np.argmax(reach[moves:]))]
        self.last_action = int(_CANDIDATES[stay[0]])
        return self.last_action
