"""The quadrotor behind ``dynamics="quadrotor"``: its airframe and its flight controller's gains.

The default airframe is PX4's simulation-in-hardware quadrotor X (the ``SIH_*`` parameters of
PX4-Autopilot's ``src/modules/sih/sih_params.c``): a 1 kg quadrotor of 0.4 m motor spacing. The
controller's gains are PX4's multicopter defaults (``MPC_*`` and ``MC_*`` parameters), converted
from PX4's normalised actuator units to this airframe's torques where PX4 normalises them. Each
field names its source. docs/design.md ("The quadrotor") gives the equations.

Both are plain frozen dataclasses, so a user flies another airframe with
``FlightConfig(dynamics="quadrotor", airframe=Airframe(mass=1.5))`` or, as an env keyword,
``airframe={"mass": 1.5}``.
"""

from __future__ import annotations

import math
from dataclasses import astuple, dataclass, fields

import numpy as np

from uavdqn.validation import checked, nonnegative_finite, number_in, positive_finite, validate

GRAVITY = 9.81


@dataclass(frozen=True)
class Airframe:
    """A quadrotor X: rigid body, four rotors with first-order motors, rotor drag.

    Attributes:
        mass: kg (PX4 ``SIH_MASS``).
        ixx: roll inertia, kg m^2 (``SIH_IXX``).
        iyy: pitch inertia, kg m^2 (``SIH_IYY``).
        izz: yaw inertia, kg m^2 (``SIH_IZZ``).
        arm: distance (m) of each rotor from the body's x and y axes: the rotors sit at
            (+-arm, +-arm) (``SIH_L_ROLL`` = ``SIH_L_PITCH``).
        max_thrust: thrust of one rotor at full speed, N (``SIH_T_MAX``).
        max_torque: yaw reaction torque of one rotor at full speed, N m (``SIH_Q_MAX``).
        motor_tau: time constant (s) of each rotor's speed following its command
            (``SIH_T_TAU``).
        drag: rotor drag: the force against the airspeed is ``drag * (sum of the four rotors'
            speeds, each a fraction of full speed) * airspeed`` (N per m/s), linear in the
            airspeed as the blades' H-force is. The default is chosen so that at hover it is
            PX4's ``SIH_KDV`` = 1.0 N/(m/s).
        drag_vertical: the same along the body's z axis (induced inflow).
    """

    mass: float = checked(1.0, positive_finite)
    ixx: float = checked(0.025, positive_finite)
    iyy: float = checked(0.025, positive_finite)
    izz: float = checked(0.030, positive_finite)
    arm: float = checked(0.2, positive_finite)
    max_thrust: float = checked(5.0, positive_finite)
    max_torque: float = checked(0.1, positive_finite)
    motor_tau: float = checked(0.05, positive_finite)
    drag: float = checked(1.0 / (4.0 * math.sqrt(GRAVITY / 20.0)), nonnegative_finite)
    drag_vertical: float = checked(1.0 / (4.0 * math.sqrt(GRAVITY / 20.0)), nonnegative_finite)

    def __post_init__(self) -> None:
        validate(self, prefix="airframe ")
        if 4 * self.max_thrust <= self.mass * GRAVITY * 1.2:
            raise ValueError(f"airframe max_thrust must lift the airframe: 4 x "
                             f"{self.max_thrust:g} N is under 1.2 x its weight "
                             f"{self.mass * GRAVITY:.3g} N; raise max_thrust or lower mass")

    @property
    def hover_speed(self) -> float:
        """Rotor speed at hover, as a fraction of full speed."""
        return math.sqrt(self.mass * GRAVITY / (4.0 * self.max_thrust))

    def row(self) -> np.ndarray:
        """The fields as one float64 row, in field order (the flight kernel's plant row)."""
        return np.array(astuple(self), dtype=np.float64)

    @classmethod
    def from_mapping(cls, values: dict) -> Airframe:
        """An airframe from a mapping of field overrides; an unknown key is refused, listing
        the valid ones."""
        names = [f.name for f in fields(cls)]
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise ValueError(f"unknown airframe field(s) {unknown}; valid fields are {names}")
        return cls(**values)


#: Index of each plant-row field (:meth:`Airframe.row`).
PLANT = {f.name: i for i, f in enumerate(fields(Airframe))}


@dataclass(frozen=True)
class Controller:
    """Gains of the cascaded flight controller: velocity -> attitude and thrust -> body rates.

    Attributes:
        vel_p_xy: horizontal velocity P gain, 1/s (PX4 ``MPC_XY_VEL_P_ACC``).
        vel_i_xy: horizontal velocity I gain, 1/s^2 (``MPC_XY_VEL_I_ACC``).
        vel_p_z: vertical velocity P gain, 1/s (``MPC_Z_VEL_P_ACC``).
        vel_i_z: vertical velocity I gain, 1/s^2 (``MPC_Z_VEL_I_ACC``).
        tilt_max_deg: largest tilt the velocity loop may ask for (``MPC_TILTMAX_AIR``).
        att_p_rp: roll and pitch attitude P gain, 1/s (``MC_ROLL_P``, ``MC_PITCH_P``).
        att_p_yaw: yaw attitude P gain, 1/s (``MC_YAW_P``).
        rate_max_rp_deg: roll and pitch rate limit, deg/s (``MC_ROLLRATE_MAX``).
        rate_max_yaw_deg: yaw rate limit, deg/s (``MC_YAWRATE_MAX``).
        rate_p_rp: roll and pitch rate P gain as angular acceleration per rate error, 1/s:
            PX4's ``MC_ROLLRATE_P`` = 0.15 of full roll torque per rad/s on the default
            airframe (full roll torque 2 arm max_thrust = 2 N m over ixx 0.025 kg m^2).
        rate_p_yaw: yaw rate P gain the same way (``MC_YAWRATE_P`` = 0.2 of full yaw torque
            4 max_torque = 0.4 N m over izz 0.03 kg m^2).
        drag_feedforward: the controller adds the thrust that its model of the airframe's drag
            needs at the commanded velocity (in still air), so a steady command is flown at its
            speed without waiting for the integrator; the integrator takes out the rest (wind,
            another airframe).
    """

    vel_p_xy: float = checked(1.8, positive_finite)
    vel_i_xy: float = checked(0.4, nonnegative_finite)
    vel_p_z: float = checked(4.0, positive_finite)
    vel_i_z: float = checked(2.0, nonnegative_finite)
    tilt_max_deg: float = checked(45.0, number_in(5.0, 80.0, "degrees"))
    att_p_rp: float = checked(6.5, positive_finite)
    att_p_yaw: float = checked(2.8, positive_finite)
    rate_max_rp_deg: float = checked(220.0, positive_finite)
    rate_max_yaw_deg: float = checked(200.0, positive_finite)
    rate_p_rp: float = checked(12.0, positive_finite)
    rate_p_yaw: float = checked(2.67, positive_finite)
    drag_feedforward: bool = True

    def __post_init__(self) -> None:
        validate(self, prefix="controller ")

    def row(self) -> np.ndarray:
        """The gains as one float64 row (angles in radians), in field order."""
        values = [math.radians(v) if f.name.endswith("_deg") else float(v)
                  for f, v in zip(fields(self), astuple(self))]
        return np.array(values, dtype=np.float64)


#: Index of each controller-row field (:meth:`Controller.row`).
GAINS = {f.name: i for i, f in enumerate(fields(Controller))}
