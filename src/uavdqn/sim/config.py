"""Configuration of the flight simulator: the UAV, its dynamics and the reward table."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from uavdqn.sim.airframe import Airframe, Controller
from uavdqn.validation import (
    boolean,
    checked,
    finite,
    int_in,
    nonnegative_finite,
    number_in,
    one_of,
    positive_finite,
    validate,
)

DYNAMICS = ("kinematic", "inertial", "quadrotor")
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
        dynamics: ``kinematic`` (the paper: each action moves exactly speed x period or
            turns one yaw step), ``inertial`` (the action sets a velocity tracked with a
            first-order lag and an acceleration limit; gusts and position noise are added to
            the position) or ``quadrotor`` (the action is a velocity and yaw-rate set-point of a
            cascaded flight controller flying a rigid-body quadrotor, :mod:`uavdqn.sim.quadrotor`;
            wind pushes the airframe through its drag and the controller pushes back).
        time_constant: inertial lag of the velocity tracking in seconds.
        max_accel: inertial acceleration limit in m/s^2.
        wind_gust_std: wind gust strength (m/s), the standard deviation of an Ornstein-Uhlenbeck
            process per axis (``inertial`` and ``quadrotor``).
        wind_gust_tau: correlation time of the gusts in seconds.
        wind_speed: the steady wind (m/s), ``quadrotor`` only.
        wind_direction_deg: where the steady wind blows towards, in degrees counter-clockwise
            from the world's +x axis (the yaw convention).
        position_noise_std: Gaussian noise added to the position each step (m), ``inertial``
            only.
        airframe: the quadrotor's :class:`~uavdqn.sim.airframe.Airframe` (PX4's SIH quadrotor
            by default).
        controller: the flight controller's :class:`~uavdqn.sim.airframe.Controller` gains.
        physics_hz: integration rate of the quadrotor inside each control period (steps per
            second; ``control_period * physics_hz`` must be a whole number).
        randomize_airframe: domain randomisation: each episode scales the UAV's mass,
            inertia, rotor thrust and torque, drag and motor time constant by independent
            factors drawn uniformly within 1 +- this fraction; the controller keeps the nominal
            airframe. 0 (the default): the nominal airframe always.
        randomize_wind: domain randomisation: each episode draws the steady wind's speed
            uniformly in [0, ``wind_speed``] and its direction uniformly, and the gusts'
            strength uniformly in [0, ``wind_gust_std``]. Off: those values exactly.
        collision_prevention: ``quadrotor`` only: the flight controller's collision
            prevention keeps this distance (m) to obstacles by limiting the velocity
            set-point towards them (PX4's ``CP_DIST``; :mod:`uavdqn.sim.prevention`). 0 (the
            default): off, the controller flies whatever the pilot commands.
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
    wind_speed: float = checked(0.0, number_in(0.0, 30.0, "m/s"))
    wind_direction_deg: float = checked(0.0, finite)
    position_noise_std: float = checked(0.0, nonnegative_finite)
    airframe: Airframe = field(default_factory=Airframe)
    controller: Controller = field(default_factory=Controller)
    physics_hz: int = checked(200, int_in(20, 2000, "steps per second"))
    randomize_airframe: float = checked(0.0, number_in(0.0, 0.5))
    randomize_wind: bool = checked(False, boolean)
    collision_prevention: float = checked(0.0, number_in(0.0, 10.0, "m"))
    collision_min_step: float = checked(0.01, positive_finite)

    def __post_init__(self) -> None:
        validate(self)
        if isinstance(self.airframe, dict):
            object.__setattr__(self, "airframe", Airframe.from_mapping(self.airframe))
        if not isinstance(self.airframe, Airframe):
            raise ValueError(f"airframe must be an Airframe or a mapping of its fields, got "
                             f"{self.airframe!r}")
        if self.dynamics == "kinematic" and (self.wind_gust_std or self.position_noise_std):
            raise ValueError("wind_gust_std and position_noise_std need dynamics='inertial' or "
                             "'quadrotor' (wind_gust_std)")
        if self.dynamics != "quadrotor" and (self.wind_speed or self.randomize_airframe
                                             or self.randomize_wind
                                             or self.collision_prevention):
            raise ValueError("wind_speed, randomize_airframe, randomize_wind and "
                             "collision_prevention need dynamics='quadrotor'")
        if self.dynamics == "quadrotor":
            if self.position_noise_std:
                raise ValueError("position_noise_std needs dynamics='inertial'; the quadrotor "
                                 "is pushed by wind_speed and wind_gust_std instead")
            substeps = self.control_period * self.physics_hz
            if abs(substeps - round(substeps)) > 1e-9 or round(substeps) < 1:
                raise ValueError(f"control_period x physics_hz must be a whole number of "
                                 f"physics steps, got {self.control_period:g} s x "
                                 f"{self.physics_hz} Hz; pick physics_hz to fit")

    @property
    def step_length(self) -> float:
        """Distance of one horizontal move in metres."""
        return self.speed * self.control_period

    @property
    def yaw_step(self) -> float:
        """Yaw step in radians."""
        return math.radians(self.yaw_step_deg)

    @property
    def random_options(self) -> list[str]:
        """The options on that make stepping draw random numbers."""
        return [n for n in ("wind_gust_std", "position_noise_std") if getattr(self, n) > 0]

    @property
    def stochastic(self) -> bool:
        """Whether stepping draws random numbers."""
        return bool(self.random_options)

    @property
    def substeps(self) -> int:
        """Physics steps of the quadrotor per control period."""
        return round(self.control_period * self.physics_hz)

    @property
    def steady_wind(self) -> tuple[float, float, float]:
        """The steady wind's world velocity (m/s)."""
        a = math.radians(self.wind_direction_deg)
        return (self.wind_speed * math.cos(a), self.wind_speed * math.sin(a), 0.0)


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
