"""Configuration of the flight simulator: the UAV, its dynamics and the reward table."""

from __future__ import annotations

import math
from dataclasses import dataclass

from uavdqn.validation import (
    checked,
    finite,
    nonnegative_finite,
    one_of,
    positive_finite,
    validate,
)

DYNAMICS = ("kinematic", "inertial")
#: How closer and farther steps are rewarded (:class:`RewardConfig`).
SHAPING = ("table", "difference")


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

    speed: float = checked(6.0, positive_finite)
    climb_speed: float = checked(4.0, positive_finite)
    control_period: float = checked(0.5, positive_finite)
    yaw_step_deg: float = checked(30.0, positive_finite)
    radius: float = checked(0.5, positive_finite)
    dynamics: str = checked("kinematic", one_of(DYNAMICS))
    time_constant: float = checked(0.4, positive_finite)
    max_accel: float = checked(8.0, positive_finite)
    wind_gust_std: float = checked(0.0, nonnegative_finite)
    wind_gust_tau: float = checked(2.0, positive_finite)
    position_noise_std: float = checked(0.0, nonnegative_finite)
    collision_min_step: float = checked(0.01, positive_finite)

    def __post_init__(self) -> None:
        validate(self)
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
        shaping: ``table`` (the paper: every closer step earns ``closer``, every farther step
            ``farther``, however far it moved) or ``difference`` (a closer or farther step
            earns ``closer`` times the distance it gained, in units of one horizontal step,
            negative when it lost ground; ``farther`` is unused). Under ``table`` a detour of
            more, smaller closer steps earns more than the straight line (a diagonal strafe
            earns +1 like a straight step, a yaw to face the goal costs ``idle``); under
            ``difference`` the progress rewards of a flight sum to the distance it covered
            towards the goal whatever the path, so only arriving sooner pays (the undiscounted
            form of potential-based shaping, Ng et al. 1999).
    """

    closer: float = checked(1.0, finite)
    farther: float = checked(-2.0, finite)
    collision: float = checked(-20.0, finite)
    destination: float = checked(20.0, finite)
    idle: float = checked(0.0, finite)
    idle_tolerance: float = checked(0.1, nonnegative_finite)
    shaping: str = checked("table", one_of(SHAPING))

    def __post_init__(self) -> None:
        validate(self)
