"""Validate the quadrotor flight model against RotorPy, a simulator we did not write.

One 10 s manoeuvre (hover, steps along each axis, a climb and a descent, a turn, then a gust)
is flown twice by the same flight controller (:func:`uavdqn.sim.quadrotor.controller`, run at
the physics rate on each simulator's own state):

- in **RotorPy**'s ``Multirotor`` (its rigid body, motors, rotor drag and RK45 integrator),
  with the default airframe's mass, inertia, rotor layout, thrust, torque, drag and motor time
  constant written into its parameters, and the controller's rotor thrusts given to it as
  motor speed commands;
- in **uavdqn**'s Numba kernel (:func:`uavdqn.sim.quadrotor.fly_quadrotors`).

It prints the largest and final distance between the two position traces and writes
``--out`` (a JSON file holding the manoeuvre, the wind and RotorPy's trace at 20 Hz: the
reference that ``tests/test_quadrotor.py`` flies ours against without RotorPy) and ``--figure``
(both traces). Needs ``pip install rotorpy``.

    python benchmarks/quadrotor_reference.py --out tests/data/quadrotor_rotorpy.json \\
        --figure docs/images/quadrotor-validation.png
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from uavdqn.fileio import atomic_write_text
from uavdqn.sim.airframe import Airframe, Controller
from uavdqn.sim.quadrotor import (
    ROTOR_X,
    ROTOR_Y,
    ROTOR_YAW,
    controller,
    fly_quadrotors,
    hover_state,
    quat_to_matrix,
)

PERIOD = 0.5       # s, the env's control period
PHYSICS_HZ = 200   # the env's physics rate
FULL_SPEED = 1000.0  # rad/s: RotorPy wants rotor speeds; ours are fractions of full speed
START = (0.0, 0.0, 20.0)


def manoeuvre() -> tuple[list[list[float]], list[float], list[list[float]]]:
    """The set-points and wind of each of the 20 control periods: world velocity commands
    (m/s), yaw rates (rad/s) and the wind at each period's end (m/s; it starts still and
    changes linearly within a period)."""
    turn = math.radians(60.0)
    plan = ([([0, 0, 0], 0.0)] * 2 + [([6, 0, 0], 0.0)] * 4 + [([0, 0, 0], 0.0)] * 2
            + [([0, 6, 0], 0.0)] * 2 + [([0, 0, 4], 0.0)] * 2 + [([0, 0, -4], 0.0)]
            + [([0, 0, 0], turn)] * 2 + [([3, 3, 0], 0.0)] * 2 + [([0, 0, 0], 0.0)] * 3)
    wind = [[0.0, 0.0, 0.0]] * 15 + [[0.0, -4.0, 0.0]] * 5
    return [list(map(float, v)) for v, _ in plan], [y for _, y in plan], wind


def fly_uavdqn(v_cmd, yaw_rate, wind, airframe: Airframe, gains: Controller) -> np.ndarray:
    """Our kernel's trace: positions (periods * substeps + 1, 3) at the physics rate."""
    nominal, g = airframe.row(), gains.row()
    sub = round(PERIOD * PHYSICS_HZ)
    pos = np.array([START], dtype=np.float64)
    vel, rates = np.zeros((1, 3)), np.zeros((1, 3))
    quat = np.array([[1.0, 0.0, 0.0, 0.0]])
    speeds, vint, _ = hover_state(nominal, nominal, g, np.zeros(3))
    speeds, vint, yaw_sp = speeds[None].copy(), vint[None].copy(), np.zeros(1)
    path = np.zeros((1, sub + 1, 3))
    trace = [pos[0].copy()]
    w0 = np.zeros((1, 3))
    for v, y, w in zip(v_cmd, yaw_rate, wind):
        w1 = np.array([w], dtype=np.float64)
        fly_quadrotors(pos, vel, quat, rates, speeds, vint, yaw_sp, np.array([v]),
                       np.array([y]), w0, w1, nominal[None], nominal, g, 1.0 / PHYSICS_HZ,
                       sub, path)
        trace.extend(path[0, 1:].copy())
        w0 = w1
    return np.array(trace)


def fly_rotorpy(v_cmd, yaw_rate, wind, airframe: Airframe, gains: Controller) -> np.ndarray:
    """RotorPy's trace under the same controller, at the physics rate."""
    from rotorpy.vehicles.multirotor import Multirotor
    from scipy.spatial.transform import Rotation

    a = airframe
    params = {
        "mass": a.mass, "Ixx": a.ixx, "Iyy": a.iyy, "Izz": a.izz,
        "Ixy": 0.0, "Ixz": 0.0, "Iyz": 0.0, "num_rotors": 4,
        "rotor_pos": {f"r{i + 1}": a.arm * np.array([ROTOR_X[i], ROTOR_Y[i], 0.0])
                      for i in range(4)},
        "rotor_directions": ROTOR_YAW.copy(), "rI": np.zeros(3),
        "c_Dx": 0.0, "c_Dy": 0.0, "c_Dz": 0.0,
        "k_eta": a.max_thrust / FULL_SPEED ** 2, "k_m": a.max_torque / FULL_SPEED ** 2,
        "k_d": a.drag / FULL_SPEED, "k_z": a.drag_vertical / FULL_SPEED,
        "k_h": 0.0, "k_flap": 0.0, "tau_m": a.motor_tau,
        "rotor_speed_min": 0.0, "rotor_speed_max": FULL_SPEED, "motor_noise_std": 0.0,
    }
    nominal, g = a.row(), gains.row()
    speeds, vint, _ = hover_state(nominal, nominal, g, np.zeros(3))
    state = {"x": np.array(START), "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]),
             "w": np.zeros(3), "wind": np.zeros(3), "rotor_speeds": speeds * FULL_SPEED}
    vehicle = Multirotor(params, initial_state=state, control_abstraction="cmd_motor_speeds",
                         aero=True, enable_ground=False)
    dt, sub = 1.0 / PHYSICS_HZ, round(PERIOD * PHYSICS_HZ)
    yaw_sp, thrusts, R = 0.0, np.zeros(4), np.zeros((3, 3))
    trace = [state["x"].copy()]
    w0 = np.zeros(3)
    for v, y, w in zip(v_cmd, yaw_rate, wind):
        w1 = np.array(w, dtype=np.float64)
        for k in range(sub):
            state["wind"] = w0 + (k + 0.5) / sub * (w1 - w0)
            x, yq, z, wq = state["q"]
            quat_to_matrix(np.array([wq, x, yq, z]), R)
            assert np.allclose(R, Rotation.from_quat(state["q"]).as_matrix(), atol=1e-9)
            yaw_sp = (yaw_sp + y * dt + math.pi) % (2 * math.pi) - math.pi
            controller(state["v"], R, state["w"], vint, yaw_sp, np.array(v), y, nominal, g, dt,
                       thrusts)
            command = FULL_SPEED * np.sqrt(thrusts / a.max_thrust)
            state = vehicle.step(state, {"cmd_motor_speeds": command}, dt)
            trace.append(state["x"].copy())
        w0 = w1
    return np.array(trace)


def main() -> None:
    """Fly both, compare, write the reference and the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="the reference JSON to write")
    parser.add_argument("--figure", type=Path, help="a PNG of both traces")
    args = parser.parse_args()
    v_cmd, yaw_rate, wind = manoeuvre()
    airframe, gains = Airframe(), Controller()
    ours = fly_uavdqn(v_cmd, yaw_rate, wind, airframe, gains)
    ref = fly_rotorpy(v_cmd, yaw_rate, wind, airframe, gains)
    gap = np.linalg.norm(ours - ref, axis=1)
    t = np.arange(len(ours)) / PHYSICS_HZ
    print(f"{t[-1]:.1f} s manoeuvre, {np.linalg.norm(np.diff(ref, axis=0), axis=1).sum():.1f} m "
          f"flown: largest gap {gap.max():.4f} m (at {t[gap.argmax()]:.2f} s), final gap "
          f"{gap[-1]:.4f} m, mean gap {gap.mean():.4f} m")
    every = PHYSICS_HZ // 20
    if args.out:
        record = {"about": "RotorPy's trace of benchmarks/quadrotor_reference.py's manoeuvre "
                           "under uavdqn's controller, for tests/test_quadrotor.py",
                  "period": PERIOD, "physics_hz": PHYSICS_HZ, "start": list(START),
                  "trace_hz": 20, "v_cmd": v_cmd, "yaw_rate": yaw_rate, "wind": wind,
                  "rotorpy": np.round(ref[::every], 5).tolist(),
                  "largest_gap_m": round(float(gap.max()), 5)}
        args.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out, json.dumps(record) + "\n")
        print(f"wrote {args.out}")
    if args.figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(4, 1, figsize=(7, 8), sharex=True)
        for k, name in enumerate("xyz"):
            axes[k].plot(t, ref[:, k], color="black", lw=2.5, alpha=0.4, label="RotorPy")
            axes[k].plot(t, ours[:, k], color="tab:red", lw=1.0, label="uavdqn")
            axes[k].set_ylabel(f"{name} (m)")
        axes[0].legend(loc="upper left")
        axes[3].plot(t, gap * 100, color="tab:blue")
        axes[3].set_ylabel("gap (cm)")
        axes[3].set_xlabel("time (s)")
        axes[0].set_title("The same controller flying RotorPy's quadrotor and uavdqn's")
        fig.tight_layout()
        args.figure.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.figure, dpi=90)
        print(f"wrote {args.figure}")


if __name__ == "__main__":
    main()
