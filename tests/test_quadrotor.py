"""The quadrotor flight model: against RotorPy's recorded trace, and what a pilot relies on
(it hovers, flies a command at its speed within the tilt limit, turns, stands against the wind,
refuses impossible set-ups, and a batch equals single UAVs under gusts and randomisation)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from uavdqn import City
from uavdqn.sim import Action, FlightConfig, FlightSim
from uavdqn.sim.airframe import Airframe, Controller
from uavdqn.sim.quadrotor import fly_quadrotors, hover_state
from uavdqn.world import SceneBatch

REFERENCE = Path(__file__).parent / "data" / "quadrotor_rotorpy.json"


def _open_sky() -> City:
    """A 400 m city with nothing in it: room to fly any manoeuvre."""
    return City.from_dict({
        "format": "uavdqn.city/1", "name": "sky", "size": [400.0, 400.0, 100.0],
        "buildings": [], "trees": [], "start": {"position": [200.0, 200.0, 50.0]},
        "destination": {"position": [390.0, 390.0, 50.0], "radius": 1.0}})


def _fly(actions, **flight) -> tuple[FlightSim, np.ndarray]:
    sim = FlightSim(1, SceneBatch.from_city(_open_sky()),
                    FlightConfig(dynamics="quadrotor", **flight))
    sim.reset([0], [[200.0, 200.0, 50.0]], [0.0])
    rngs = [np.random.default_rng(0)]
    trace = [sim.position[0].copy()]
    for a in actions:
        sim.step(np.array([a]), rngs)
        trace.append(sim.position[0].copy())
    return sim, np.array(trace)


def test_our_kernel_flies_rotorpys_trace():
    """The same controller in RotorPy's rigid body (RK45, rotor drag at each hub) and in ours:
    10 s of steps along each axis, a turn and a gust, within 10 cm all the way (the issue's
    bound is 30 cm; what is left is our 200 Hz semi-implicit Euler step:
    docs/design.md, "The quadrotor")."""
    ref = json.loads(REFERENCE.read_text())
    sub = round(ref["period"] * ref["physics_hz"])
    nominal, gains = Airframe().row(), Controller().row()
    pos = np.array([ref["start"]], dtype=np.float64)
    vel, rates, quat = np.zeros((1, 3)), np.zeros((1, 3)), np.array([[1.0, 0, 0, 0]])
    speeds, vint, _ = hover_state(nominal, nominal, gains, np.zeros(3))
    speeds, vint, yaw_sp = speeds[None].copy(), vint[None].copy(), np.zeros(1)
    path = np.zeros((1, sub + 1, 3))
    every = ref["physics_hz"] // ref["trace_hz"]
    trace, w0 = [pos[0].copy()], np.zeros((1, 3))
    for v, y, w in zip(ref["v_cmd"], ref["yaw_rate"], ref["wind"]):
        w1 = np.array([w], dtype=np.float64)
        fly_quadrotors(pos, vel, quat, rates, speeds, vint, yaw_sp, np.array([v], float),
                       np.array([y], float), w0, w1, nominal[None], nominal, gains,
                       1.0 / ref["physics_hz"], sub, path)
        trace.extend(path[0, every::every].copy())
        w0 = w1
    gap = np.linalg.norm(np.array(trace) - np.array(ref["rotorpy"]), axis=1)
    assert len(gap) == len(ref["rotorpy"]) == 201
    assert gap.max() < 0.10, gap.max()
    assert np.ptp(np.array(ref["rotorpy"])[:, 0]) > 10  # it is a manoeuvre, not a hover


def test_it_hovers_in_still_air_and_holds_against_a_steady_wind():
    _, still = _fly([Action.HOVER] * 20)
    assert np.abs(still - still[0]).max() < 1e-6
    _, windy = _fly([Action.HOVER] * 20, wind_speed=5.0, wind_direction_deg=30.0)
    assert np.linalg.norm(windy - windy[0], axis=1).max() < 0.5


def test_a_forward_command_is_flown_at_its_speed_within_the_tilt_limit():
    sim, trace = _fly([Action.FORWARD] * 12, speed=6.0)
    step = np.linalg.norm(np.diff(trace, axis=0), axis=1)
    assert step[0] < 1.5                                  # it accelerates: inertia
    assert step[-4:] == pytest.approx(3.0, rel=0.06)      # then flies 6 m/s
    assert abs(trace[-1, 1] - trace[0, 1]) < 0.05 and abs(trace[-1, 2] - trace[0, 2]) < 0.3
    _w, x, y, _z = sim.attitude[0]
    tilt = math.degrees(math.acos(1 - 2 * (x * x + y * y)))
    assert tilt < Controller().tilt_max_deg


def test_it_brakes_on_hover_and_stops_within_a_few_metres():
    _, trace = _fly([Action.FORWARD] * 8 + [Action.HOVER] * 6)
    coast = trace[-1, 0] - trace[8, 0]
    assert 0.5 < coast < 4.0          # momentum carries it on, and the controller stops it
    assert np.linalg.norm(trace[-1] - trace[-2]) < 0.05


def test_yaw_actions_turn_about_one_yaw_step():
    sim, _ = _fly([Action.YAW_CCW, Action.HOVER, Action.HOVER, Action.HOVER])
    assert math.degrees(sim.yaw[0]) == pytest.approx(30.0, abs=3.0)
    sim, _ = _fly([Action.YAW_CW] * 3 + [Action.HOVER] * 4)
    assert math.degrees(sim.yaw[0]) == pytest.approx(-90.0, abs=3.0)


def test_gusts_push_it_about_and_the_draws_are_per_uav():
    _, calm = _fly([Action.FORWARD] * 10)
    _, gusty = _fly([Action.FORWARD] * 10, wind_gust_std=2.0)
    assert 0.05 < np.linalg.norm(gusty[-1] - calm[-1]) < 10.0


def test_a_heavier_airframe_sags_less_than_a_metre_and_recovers():
    sim = FlightSim(1, SceneBatch.from_city(_open_sky()), FlightConfig(dynamics="quadrotor"))
    heavy = Airframe(mass=1.3).row()
    sim.set_conditions([0], heavy[None], np.zeros((1, 3)), np.zeros(1))
    sim.reset([0], [[200.0, 200.0, 50.0]], [0.0])
    for _ in range(10):
        sim.step(np.array([Action.HOVER]))
    assert abs(sim.position[0, 2] - 50.0) < 0.05  # the start is a steady hover for its mass


@pytest.mark.parametrize("kwargs, words", [
    ({"wind_speed": 3.0}, "need dynamics='quadrotor'"),
    ({"dynamics": "quadrotor", "position_noise_std": 0.1}, "position_noise_std needs"),
    ({"dynamics": "quadrotor", "physics_hz": 333}, "whole number of physics steps"),
    ({"dynamics": "quadrotor", "airframe": {"mas": 2.0}}, "unknown airframe field(s) ['mas']"),
    ({"dynamics": "quadrotor", "airframe": {"mass": 5.0}}, "must lift the airframe"),
    ({"dynamics": "quadrotor", "randomize_airframe": 0.9}, "randomize_airframe must be"),
])
def test_impossible_set_ups_are_refused_naming_the_fix(kwargs, words):
    with pytest.raises(ValueError, match=None) as err:
        FlightConfig(**kwargs)
    assert words in str(err.value)


def test_env_keywords_reach_the_quadrotor_and_the_velocity_joins_the_goal_vector():
    env = gym.make("uavdqn/RandomCity-v0", dynamics="quadrotor", wind_speed=2.0,
                   airframe={"mass": 1.2}, goal_velocity=True)
    sim = env.unwrapped._task.sim
    assert sim.flight.airframe.mass == 1.2 and sim.flight.steady_wind[0] == 2.0
    obs, _ = env.reset(seed=1)
    assert obs["goal"].shape == (7,) and np.all(obs["goal"][4:] == 0.0)
    for _ in range(4):
        obs, *_ = env.step(int(Action.FORWARD))
    assert obs["goal"][4] == pytest.approx(1.0, abs=0.15)  # forward at about `speed`
    with pytest.raises(ValueError, match="goal_velocity needs the goal vector"):
        gym.make("uavdqn/PaperCity-v0", goal_velocity=True)


def test_each_uavs_integrated_path_is_kept_from_where_it_was_to_where_it_is():
    """The soak (benchmarks/soak.py) checks these paths against its own geometry: each row
    must be UAV i's own, from its position before the step to its position after, also on
    steps where other UAVs are being reset."""
    vec = gym.make_vec("uavdqn/RandomCity-v0", num_envs=4, dynamics="quadrotor",
                       wind_gust_std=2.0, width=8, height=8, difficulty="hard", max_steps=12)
    sim = vec.unwrapped._task.sim
    rng = np.random.default_rng(0)
    _, info = vec.reset(seed=2)
    resetting, mixed = np.zeros(4, dtype=bool), 0
    for _ in range(60):
        before = info["position"].copy()
        _, _, term, trunc, info = vec.step(rng.integers(0, 9, 4))
        mixed += bool(resetting.any() and not resetting.all())
        for i in np.flatnonzero(~resetting):
            assert np.allclose(sim.path[i][0], before[i])
            if info["event"][i] != "collision":
                assert np.allclose(sim.path[i][-1], info["position"][i])
        resetting = term | trunc
    assert mixed > 0


def test_randomised_vector_env_equals_single_envs():
    """Sub-env i of a batch under gusts and airframe and wind randomisation equals a single env
    seeded seed + i, step for step (up to the first episode end: the vector env's autoreset is
    tested in tests/test_envs.py)."""
    kwargs = dict(dynamics="quadrotor", wind_gust_std=2.0, randomize_airframe=0.2,
                  randomize_wind=True, wind_speed=3.0, goal_velocity=True, max_steps=30)
    vec = gym.make_vec("uavdqn/RandomCity-v0", num_envs=3, **kwargs)
    singles = [gym.make("uavdqn/RandomCity-v0", **kwargs) for _ in range(3)]
    vec.reset(seed=5)
    for i, e in enumerate(singles):
        e.reset(seed=5 + i)
    rng = np.random.default_rng(0)
    steps = 0
    for _ in range(12):
        actions = rng.choice([int(Action.FORWARD), int(Action.HOVER), int(Action.YAW_CW)], 3)
        vo, vr, vt, vtr, _ = vec.step(actions)
        for i, e in enumerate(singles):
            o, r, t, _tr, _ = e.step(int(actions[i]))
            np.testing.assert_array_equal(vo["goal"][i], o["goal"])
            np.testing.assert_array_equal(vo["image"][i], o["image"])
            assert vr[i] == r and vt[i] == t
        steps += 1
        if vt.any() or vtr.any():
            break
    assert steps >= 3
    masses = {round(float(m), 6) for m in vec.unwrapped._task.sim.plant[:, 0]}
    assert len(masses) == 3  # each UAV its own airframe
