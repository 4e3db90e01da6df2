"""Configuration of the flight simulator: the UAV, its dynamics and the reward table."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

DYNAMICS = ("kinematic", "inertial")


def _check_positive(obj, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise ValueError(f"{name} must be a positive finite number, got {v!r}")


def _check_nonnegative(obj, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")


@dataclass(frozen=True)
class FlightConfig:
    """The UAV and how it moves.

    Attributes:
        speed: horizontal speed of the forward/backward/left/right actions in m/s.
        climb_speed: vertical speed of up/down in m/s.
        control_period: seconds per step (one action per step).
        yaw_step_deg: heading change of one yaw action in degrees.
        radius: the UAV is a sphere of this radius (m) for collisions.
        dynamics: ``kinematic`` (each action moves exactly speed x period or turns one yaw
            step) or ``inertial`` (the action sets a velocity that is tracked with a first-order
            lag and an acceleration limit, plus optional wind gusts and position noise).
        time_constant: inertial lag of the velocity tracking in seconds.
        max_accel: inertial acceleration limit in m/s^2.
        wind_gust_std: inertial wind gust strength (m/s); an Ornstein-Uhlenbeck process.
        wind_gust_tau: correlation time of the gusts in seconds.
        position_noise_std: Gaussian noise added to the position each step (m).
        collision_min_step: floor of the continuous collision march (m).
    """

    speed: float = 6.0
    climb_speed: float = 4.0
    control_period: float = 0.5
    yaw_step_deg: float = 30.0
    radius: float = 0.5
    dynamics: str = "kinematic"
    time_constant: float = 0.4
    max_accel: float = 8.0
    wind_gust_std: float = 0.0
    wind_gust_tau: float = 2.0
    position_noise_std: float = 0.0
    collision_min_step: float = 0.01

    def __post_init__(self) -> None:
        _check_positive(self, "speed", "climb_speed", "control_period", "yaw_step_deg",
                        "radius", "time_constant", "max_accel", "wind_gust_tau",
                        "collision_min_step")
        _check_nonnegative(self, "wind_gust_std", "position_noise_std")
        if self.dynamics not in DYNAMICS:
            raise ValueError(f"dynamics must be one of {DYNAMICS}, got {self.dynamics!r}")
        if self.dynamics == "kinematic" and (self.wind_gust_std or self.position_noise_std):
            raise ValueError("wind_gust_std and position_noise_std need dynamics='inertial'")

    @property
    def step_length(self) -> float:
        """Distance of one horizontal move in metres."""
        return self.speed * self.control_period

    @property
    def yaw_step(self) -> float:
        """Yaw step in radians."""
        return math.radians(self.yaw_step_deg)

    @property
    def stochastic(self) -> bool:
        """Whether stepping draws random numbers."""
        return self.wind_gust_std > 0 or self.position_noise_std > 0


@dataclass(frozen=True)
class RewardConfig:
    """The paper's Table 1, per step, plus the idle band.

    Attributes:
        closer: reward when the distance to the destination shrinks (+1 in the paper).
        farther: reward when it grows (-2).
        collision: reward on a collision, which ends the episode (-20).
        destination: reward on reaching the destination, which ends the episode (+20).
        idle: reward when the distance changes by less than ``idle_tolerance`` (hover, yaw).
        idle_tolerance: metres of distance change still counted as idle.
    """

    closer: float = 1.0
    farther: float = -2.0
    collision: float = -20.0
    destination: float = 20.0
    idle: float = 0.0
    idle_tolerance: float = 0.1

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"reward {f.name} must be a finite number, got {v!r}")
        _check_nonnegative(self, "idle_tolerance")
