"""The quadrotor flight model: a cascaded flight controller over 6-DoF rigid-body dynamics.

Each action is a world-frame velocity set-point and a yaw rate (:mod:`uavdqn.sim.dynamics`
turns the nine actions into them). Inside each control period one Numba kernel integrates all
UAVs at a fixed physics rate (200 Hz by default), running per UAV and per physics step:

1. the **velocity loop** (PI, PX4's ``MPC_*_VEL_*``) turns the velocity error into an
   acceleration set-point, plus the controller's model of drag at the commanded velocity;
2. that acceleration and gravity make a **thrust vector**, tilted at most ``tilt_max``, whose
   direction and the yaw set-point make the attitude set-point (Lee et al. 2010's SO(3) form);
3. the **attitude loop** (P, ``MC_*_P``) turns the attitude error into body-rate set-points,
   limited, with the yaw rate fed forward;
4. the **rate loop** (P plus the gyroscopic term) asks for body torques; the mixer turns
   collective thrust and torques into four rotor thrusts within their limits;
5. the **airframe** follows: each rotor's speed lags its command (first order), thrust and yaw
   torque go with speed squared, rotor drag opposes the air's velocity at each hub (ground
   velocity minus wind, plus the rotation) in proportion to the rotor's speed, and the rigid
   body integrates (semi-implicit Euler, quaternion attitude).

The controller knows the nominal airframe only; the plant flies the UAV's own (randomised)
one, so a heavier UAV sags until the integrator catches it, as a real one does. The kernel
records the path at every physics step so the simulator can sweep the UAV's sphere along it.

Frames: world x, y, z with z up; body x forward, y left, z up; yaw counter-clockwise from +x.
The four rotors sit at (+-arm, +-arm) in PX4's quadrotor X order: front right and rear left
turn counter-clockwise, front left and rear right clockwise.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from uavdqn.sim.airframe import GAINS, GRAVITY, PLANT

#: Rotor positions as signs of (x, y) times the arm, and each rotor's yaw-torque sign.
ROTOR_X = np.array([1.0, -1.0, 1.0, -1.0])
ROTOR_Y = np.array([-1.0, 1.0, 1.0, -1.0])
ROTOR_YAW = np.array([-1.0, -1.0, 1.0, 1.0])

_M, _IXX, _IYY, _IZZ = PLANT["mass"], PLANT["ixx"], PLANT["iyy"], PLANT["izz"]
_ARM, _TMAX, _QMAX = PLANT["arm"], PLANT["max_thrust"], PLANT["max_torque"]
_TAU, _DRAG, _DRAGZ = PLANT["motor_tau"], PLANT["drag"], PLANT["drag_vertical"]
_VPXY, _VIXY, _VPZ, _VIZ = (GAINS["vel_p_xy"], GAINS["vel_i_xy"], GAINS["vel_p_z"],
                            GAINS["vel_i_z"])
_TILT, _APRP, _APY = GAINS["tilt_max_deg"], GAINS["att_p_rp"], GAINS["att_p_yaw"]
_RMRP, _RMY = GAINS["rate_max_rp_deg"], GAINS["rate_max_yaw_deg"]
_RPRP, _RPY, _FF = GAINS["rate_p_rp"], GAINS["rate_p_yaw"], GAINS["drag_feedforward"]
#: The velocity integrator's reach, as an acceleration (m/s^2) per axis.
INTEGRATOR_LIMIT = 5.0


@nb.njit(cache=True, nogil=True)
def quat_to_matrix(q, R):
    """Write the rotation matrix (body to world) of unit quaternion q = (w, x, y, z) into R."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - w * z)
    R[0, 2] = 2 * (x * z + w * y)
    R[1, 0] = 2 * (x * y + w * z)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - w * x)
    R[2, 0] = 2 * (x * z - w * y)
    R[2, 1] = 2 * (y * z + w * x)
    R[2, 2] = 1 - 2 * (x * x + y * y)


@nb.njit(cache=True, nogil=True)
def controller(velocity, R, rates, vint, yaw_sp, v_sp, yaw_rate, nominal, gains, dt, thrusts):
    """One step of the cascaded controller for one UAV; writes four rotor thrust commands (N)
    into ``thrusts`` and updates the velocity integrator ``vint`` in place.

    Args:
        velocity: the UAV's world velocity (3,).
        R: its attitude (3, 3), body to world.
        rates: its body rates (3,), rad/s.
        vint: the velocity loop's integral of the error (3,).
        yaw_sp: the yaw set-point (rad).
        v_sp, yaw_rate: the commanded world velocity (3,) and yaw rate (rad/s).
        nominal: the airframe row the controller was tuned for.
        gains: the controller row.
    """
    m = nominal[_M]
    tmax = nominal[_TMAX]
    # 1. velocity loop
    limit_xy = INTEGRATOR_LIMIT / max(gains[_VIXY], 1e-9)
    limit_z = INTEGRATOR_LIMIT / max(gains[_VIZ], 1e-9)
    vint[0] = min(max(vint[0] + (v_sp[0] - velocity[0]) * dt, -limit_xy), limit_xy)
    vint[1] = min(max(vint[1] + (v_sp[1] - velocity[1]) * dt, -limit_xy), limit_xy)
    vint[2] = min(max(vint[2] + (v_sp[2] - velocity[2]) * dt, -limit_z), limit_z)
    ax = gains[_VPXY] * (v_sp[0] - velocity[0]) + gains[_VIXY] * vint[0]
    ay = gains[_VPXY] * (v_sp[1] - velocity[1]) + gains[_VIXY] * vint[1]
    az = gains[_VPZ] * (v_sp[2] - velocity[2]) + gains[_VIZ] * vint[2]
    if gains[_FF] > 0:
        # the nominal airframe's drag at hover, per m/s, as an acceleration
        per = 4.0 * math.sqrt(m * GRAVITY / (4.0 * tmax)) / m
        ax += per * nominal[_DRAG] * v_sp[0]
        ay += per * nominal[_DRAG] * v_sp[1]
        az += per * nominal[_DRAGZ] * v_sp[2]
    # 2. thrust vector, tilt and thrust limits (vertical first, as PX4 does)
    fx, fy = m * ax, m * ay
    fz = min(max(m * (az + GRAVITY), 0.1 * m * GRAVITY), 0.95 * 4.0 * tmax)
    horizontal = math.sqrt(fx * fx + fy * fy)
    reach = min(fz * math.tan(gains[_TILT]), math.sqrt(max((4.0 * tmax) ** 2 - fz * fz, 0.0)))
    if horizontal > reach:
        fx *= reach / horizontal
        fy *= reach / horizontal
    norm = math.sqrt(fx * fx + fy * fy + fz * fz)
    b3x, b3y, b3z = fx / norm, fy / norm, fz / norm
    thrust = min(max(fx * R[0, 2] + fy * R[1, 2] + fz * R[2, 2], 0.0), 4.0 * tmax)
    # desired attitude (columns b1, b2, b3): body z along the thrust, x towards the yaw set-point
    cx, cy = math.cos(yaw_sp), math.sin(yaw_sp)
    b2x, b2y, b2z = -b3z * cy, b3z * cx, b3x * cy - b3y * cx   # b3 x (cx, cy, 0)
    n2 = math.sqrt(b2x * b2x + b2y * b2y + b2z * b2z)
    b2x, b2y, b2z = b2x / n2, b2y / n2, b2z / n2
    b1x, b1y, b1z = b2y * b3z - b2z * b3y, b2z * b3x - b2x * b3z, b2x * b3y - b2y * b3x
    # 3. attitude loop: e_R = vee(Rd^T R - R^T Rd) / 2, column by column
    ex = 0.5 * (b3x * R[0, 1] + b3y * R[1, 1] + b3z * R[2, 1]
                - b2x * R[0, 2] - b2y * R[1, 2] - b2z * R[2, 2])
    ey = 0.5 * (b1x * R[0, 2] + b1y * R[1, 2] + b1z * R[2, 2]
                - b3x * R[0, 0] - b3y * R[1, 0] - b3z * R[2, 0])
    ez = 0.5 * (b2x * R[0, 0] + b2y * R[1, 0] + b2z * R[2, 0]
                - b1x * R[0, 1] - b1y * R[1, 1] - b1z * R[2, 1])
    lim, lim_yaw = gains[_RMRP], gains[_RMY]
    wx = min(max(-gains[_APRP] * ex, -lim), lim)
    wy = min(max(-gains[_APRP] * ey, -lim), lim)
    wz = min(max(-gains[_APY] * ez + yaw_rate * R[2, 2], -lim_yaw), lim_yaw)
    # 4. rate loop and mixer
    jx, jy, jz = nominal[_IXX], nominal[_IYY], nominal[_IZZ]
    p, q, r = rates[0], rates[1], rates[2]
    tx = jx * gains[_RPRP] * (wx - p) + (jz - jy) * q * r
    ty = jy * gains[_RPRP] * (wy - q) + (jx - jz) * p * r
    tz = jz * gains[_RPY] * (wz - r) + (jy - jx) * p * q
    arm = nominal[_ARM]
    k_yaw = nominal[_QMAX] / tmax
    for i in range(4):
        f = 0.25 * (thrust + tx * ROTOR_Y[i] / arm - ty * ROTOR_X[i] / arm
                    + tz * ROTOR_YAW[i] / k_yaw)
        thrusts[i] = min(max(f, 0.0), tmax)


@nb.njit(cache=True, nogil=True)
def airframe_derivatives(R, vel, rates, speeds, wind, plant, force, torque):
    """World force (3,) and body torque (3,) on one UAV, written into ``force`` and ``torque``.

    Each rotor's thrust and yaw torque go with its speed squared; its drag (the blades'
    H-force) opposes the air's velocity at its hub (the body's airspeed plus the rotation's
    ``rates x r``) in proportion to its speed, and acts at the hub, so it damps rotations too.

    Args:
        speeds: the four rotors' speeds as fractions of full speed.
        wind: the wind's world velocity (3,).
        plant: the UAV's airframe row.
    """
    tmax, qmax, arm = plant[_TMAX], plant[_QMAX], plant[_ARM]
    kxy, kz = plant[_DRAG], plant[_DRAGZ]
    # airspeed in the body frame, R^T (v - wind)
    ax, ay, az = vel[0] - wind[0], vel[1] - wind[1], vel[2] - wind[2]
    bx = R[0, 0] * ax + R[1, 0] * ay + R[2, 0] * az
    by = R[0, 1] * ax + R[1, 1] * ay + R[2, 1] * az
    bz = R[0, 2] * ax + R[1, 2] * ay + R[2, 2] * az
    p, q, r = rates[0], rates[1], rates[2]
    fx = fy = fz = 0.0
    tx = ty = tz = 0.0
    for i in range(4):
        rx, ry = ROTOR_X[i] * arm, ROTOR_Y[i] * arm
        s = speeds[i]
        f = tmax * s * s
        # the hub's airspeed: body airspeed + rates x (rx, ry, 0)
        hx = -kxy * s * (bx - r * ry)
        hy = -kxy * s * (by + r * rx)
        hz = -kz * s * (bz + p * ry - q * rx)
        fx += hx
        fy += hy
        fz += f + hz
        # r x (H + thrust), r = (rx, ry, 0)
        tx += ry * (f + hz)
        ty -= rx * (f + hz)
        tz += rx * hy - ry * hx + ROTOR_YAW[i] * qmax * s * s
    for k in range(3):
        force[k] = R[k, 0] * fx + R[k, 1] * fy + R[k, 2] * fz
    force[2] -= plant[_M] * GRAVITY
    torque[0], torque[1], torque[2] = tx, ty, tz


@nb.njit(cache=True, nogil=True)
def integrate_attitude(q, rates, dt):
    """q <- q (x) exp(rates dt / 2), renormalised (body rates, rad/s)."""
    wx, wy, wz = rates[0] * dt, rates[1] * dt, rates[2] * dt
    angle = math.sqrt(wx * wx + wy * wy + wz * wz)
    if angle < 1e-12:
        return
    s = math.sin(0.5 * angle) / angle
    dw, dx, dy, dz = math.cos(0.5 * angle), wx * s, wy * s, wz * s
    w, x, y, z = q[0], q[1], q[2], q[3]
    q[0] = w * dw - x * dx - y * dy - z * dz
    q[1] = w * dx + x * dw + y * dz - z * dy
    q[2] = w * dy - x * dz + y * dw + z * dx
    q[3] = w * dz + x * dy - y * dx + z * dw
    n = math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    for k in range(4):
        q[k] /= n


@nb.njit(cache=True, nogil=True)
def fly_quadrotors(pos, vel, quat, rates, speeds, vint, yaw_sp, v_cmd, yaw_rate, wind0, wind1,
                   plant, nominal, gains, dt, substeps, path):
    """Fly N quadrotors through one control period of ``substeps`` physics steps of ``dt``.

    The state arrays (``pos``, ``vel``, ``quat``, ``rates``, ``speeds``, ``vint``, ``yaw_sp``;
    one row per UAV) are updated in place; ``path`` (N, substeps + 1, 3) receives the position
    before and after every physics step. The wind blows at ``wind0`` at the start of the period
    and ``wind1`` at its end, linearly between. ``plant`` (N, fields) is each UAV's airframe,
    ``nominal`` the one the controller assumes.
    """
    n = pos.shape[0]
    R = np.empty((3, 3))
    thrusts = np.empty(4)
    force = np.empty(3)
    torque = np.empty(3)
    wind = np.empty(3)
    for u in range(n):
        row = plant[u]
        alpha = 1.0 - math.exp(-dt / row[_TAU])
        for k in range(3):
            path[u, 0, k] = pos[u, k]
        for step in range(substeps):
            h = (step + 0.5) / substeps
            for k in range(3):
                wind[k] = wind0[u, k] + h * (wind1[u, k] - wind0[u, k])
            quat_to_matrix(quat[u], R)
            yaw_sp[u] += yaw_rate[u] * dt
            if yaw_sp[u] > math.pi:
                yaw_sp[u] -= 2 * math.pi
            elif yaw_sp[u] < -math.pi:
                yaw_sp[u] += 2 * math.pi
            controller(vel[u], R, rates[u], vint[u], yaw_sp[u], v_cmd[u], yaw_rate[u], nominal,
                       gains, dt, thrusts)
            for i in range(4):
                command = math.sqrt(thrusts[i] / nominal[_TMAX])
                speeds[u, i] += alpha * (command - speeds[u, i])
            airframe_derivatives(R, vel[u], rates[u], speeds[u], wind, row, force, torque)
            for k in range(3):
                vel[u, k] += dt * force[k] / row[_M]
                pos[u, k] += dt * vel[u, k]
                path[u, step + 1, k] = pos[u, k]
            p, q, r = rates[u, 0], rates[u, 1], rates[u, 2]
            jx, jy, jz = row[_IXX], row[_IYY], row[_IZZ]
            rates[u, 0] += dt * (torque[0] - (jz - jy) * q * r) / jx
            rates[u, 1] += dt * (torque[1] - (jx - jz) * p * r) / jy
            rates[u, 2] += dt * (torque[2] - (jy - jx) * p * q) / jz
            integrate_attitude(quat[u], rates[u], dt)


def headings(quats: np.ndarray) -> np.ndarray:
    """Yaw (rad) of each quaternion's body x axis (M, 4) -> (M,)."""
    w, x, y, z = quats.T
    return np.arctan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z))


def hover_state(plant_row: np.ndarray, nominal: np.ndarray, gains: np.ndarray,
                wind: np.ndarray, yaw: float = 0.0
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rotor speeds (4,), velocity integrator (3,), attitude quaternion (4,)) of a UAV
    hovering steadily at heading ``yaw`` in a steady ``wind`` (3,): tilted into the wind, its
    rotors hold its weight and the wind's push, and the integrator holds what the controller's
    nominal hover thrust lacks (an episode starts in hover, as a UAV does some time after
    take-off)."""
    weight = plant_row[_M] * GRAVITY
    # the drag at hover speed pushes along the wind; thrust tilts to hold it (two passes: the
    # rotors' speed sets the drag, the needed thrust sets the speed)
    speed = math.sqrt(weight / (4.0 * plant_row[_TMAX]))
    for _ in range(3):
        push = 4.0 * speed * plant_row[_DRAG] * np.array([wind[0], wind[1], 0.0])
        thrust = np.array([-push[0], -push[1], weight])
        speed = math.sqrt(float(np.linalg.norm(thrust)) / (4.0 * plant_row[_TMAX]))
    # the controller asks for m_nom (a + g e_z) in its own thrust units: what the plant needs
    need = thrust * (nominal[_TMAX] / plant_row[_TMAX] / nominal[_M]) - np.array(
        [0.0, 0.0, GRAVITY])
    vint = np.zeros(3)
    for k, gain in ((0, gains[_VIXY]), (1, gains[_VIXY]), (2, gains[_VIZ])):
        if gain > 0:
            limit = INTEGRATOR_LIMIT / gain
            vint[k] = min(max(need[k] / gain, -limit), limit)
    return np.full(4, speed), vint, _attitude(thrust / np.linalg.norm(thrust), yaw)


def _attitude(b3: np.ndarray, yaw: float) -> np.ndarray:
    """Unit quaternion (w, x, y, z) with body z along ``b3`` and body x towards ``yaw``."""
    b2 = np.cross(b3, [math.cos(yaw), math.sin(yaw), 0.0])
    b2 /= np.linalg.norm(b2)
    R = np.stack([np.cross(b2, b3), b2, b3], axis=1)
    w = math.sqrt(max(1.0 + R[0, 0] + R[1, 1] + R[2, 2], 1e-12)) / 2.0
    return np.array([w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w),
                     (R[1, 0] - R[0, 1]) / (4 * w)])
