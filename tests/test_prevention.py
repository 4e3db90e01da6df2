"""Collision prevention (``collision_prevention``): the controller's guard below the pilot.

What a user relies on: held into a wall, in gusts, the UAV stops short of it instead of hitting
it; it can still fly along a wall it is close to; the clearance it measures is the geometry's;
the guard's prediction of each period follows the quadrotor in a steady wind; and its braking
model predicts where the real quadrotor stops."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from reference import clearance, dense_polyline
from uavdqn import City
from uavdqn.sim import Action, FlightConfig, FlightSim
from uavdqn.sim.actions import YAW_SIGN
from uavdqn.sim.dynamics import set_point_velocity
from uavdqn.sim.prevention import loop_gains, measured_wind, predicted_paths, stop_paths
from uavdqn.sim.reward import EVENT_COLLISION
from uavdqn.world import SceneBatch, generate_city
from uavdqn.world.sweep import path_clearance


def _wall_city() -> City:
    """A long wall across the x axis at x = 60 m, and room to fly at it."""
    return City.from_dict({
        "format": "uavdqn.city/1", "name": "wall", "size": [100.0, 100.0, 40.0],
        "buildings": [{"center": [61.0, 50.0], "size": [2.0, 80.0], "height": 30.0}],
        "trees": [], "start": {"position": [20.0, 50.0, 10.0]},
        "destination": {"position": [90.0, 50.0, 10.0], "radius": 1.0}})


def _sim(city: City, keep: float, gusts: float = 0.0) -> FlightSim:
    return FlightSim(1, SceneBatch.from_city(city),
                     FlightConfig(dynamics="quadrotor", wind_gust_std=gusts,
                                  collision_prevention=keep))


def _held_at_the_wall(keep: float, gusts: float, x: float, y: float, yaw: float,
                      seed: int) -> tuple[bool, float]:
    """Hold ``forward`` for 40 steps towards the wall: (whether it touched it, the gap left)."""
    sim = _sim(_wall_city(), keep, gusts=gusts)
    sim.reset([0], [[x, y, 10.0]], [yaw])
    rngs = [np.random.default_rng(seed)]
    for _ in range(40):
        if sim.step(np.array([Action.FORWARD]), rngs).events[0] == EVENT_COLLISION:
            return True, 0.0
    return False, 60.0 - 0.5 - sim.position[0, 0]


@given(y=st.floats(30.0, 70.0), x=st.floats(10.0, 50.0), yaw=st.floats(-0.3, 0.3),
       seed=st.integers(0, 2**16), keep=st.sampled_from([1.5, 3.0]))
@settings(max_examples=25, deadline=None, derandomize=True)
def test_held_at_a_wall_in_gusts_it_stops_short_instead_of_hitting(y, x, yaw, seed, keep):
    """Gusts of 1 m/s: it never touches the wall, and it gets there (not stuck far off)."""
    touched, gap = _held_at_the_wall(keep, 1.0, x, y, yaw, seed)
    assert not touched
    assert gap < keep + 3.0


@pytest.mark.parametrize("keep", [1.0, 1.5])
def test_in_gusts_of_2_m_s_few_flights_held_at_a_wall_touch_it(keep):
    """The guard limits set-points and holds no position: in gusts of 2 m/s the strongest
    gusts push a UAV hovering 1-1.5 m from a wall into it now and then (a few in 150 such
    flights, ``scripts/guard_at_a_wall.py``). Of 40 seeded flights at most 2 touch it, also at
    1 m, where a gust often leaves no set-point that stops clear (flying the command then, as
    the guard once did, 5 touched); without the guard, all."""
    rng = np.random.default_rng(7)
    starts = [(rng.uniform(10, 50), rng.uniform(30, 70), rng.uniform(-0.3, 0.3))
              for _ in range(40)]
    guarded = sum(_held_at_the_wall(keep, 2.0, x, y, yaw, k)[0]
                  for k, (x, y, yaw) in enumerate(starts))
    assert guarded <= 2
    if keep == 1.5:
        bare = sum(_held_at_the_wall(0.0, 2.0, x, y, yaw, k)[0]
                   for k, (x, y, yaw) in enumerate(starts))
        assert bare == len(starts)


def test_it_still_flies_along_a_wall_it_is_closer_to_than_the_kept_distance():
    sim = _sim(_wall_city(), 1.5)
    sim.reset([0], [[59.0, 20.0, 10.0]], [math.pi / 2])  # 0.5 m clear, facing along it
    for _ in range(10):
        assert sim.step(np.array([Action.FORWARD])).events[0] != EVENT_COLLISION
    assert sim.position[0, 1] > 40.0  # 10 steps of 3 m, less the start-up


def test_a_uav_drifting_at_a_wall_backs_off():
    sim = _sim(_wall_city(), 1.5)
    sim.reset([0], [[57.5, 50.0, 10.0]], [0.0])
    sim.velocity[0] = [2.0, 0.0, 0.0]  # a gust's push towards the wall, 2 m short of it
    for _ in range(6):
        assert sim.step(np.array([Action.HOVER])).events[0] != EVENT_COLLISION
    assert 60.0 - 0.5 - sim.position[0, 0] > 1.0


def test_the_guards_prediction_follows_the_quadrotor_in_a_steady_crosswind():
    """In a steady 4 m/s crosswind, through forward flight, a sidestep, hover, a climb, a turn
    and a reversal, the guard's predicted end of each period (the flight model in the wind it
    measures) is within 0.05 m of where the quadrotor ends it; the velocity loop's
    linear model alone misses by over 0.5 m."""
    cfg = FlightConfig(dynamics="quadrotor", wind_speed=4.0, wind_direction_deg=90.0)
    sim = FlightSim(1, SceneBatch.from_city(_wall_city()), cfg)
    sim.reset([0], [[10.0, 50.0, 10.0]], [0.0])
    k = loop_gains(cfg)
    guard, linear = [], []
    for action in [Action.FORWARD] * 4 + [Action.LEFT] * 2 + [Action.HOVER] * 2 + [
            Action.UP, Action.YAW_CW, Action.RIGHT, Action.BACKWARD, Action.HOVER]:
        actions = np.array([action])
        state = [a.copy() for a in (sim.position, sim.velocity, sim.attitude, sim.rates,
                                    sim.rotor_speeds, sim.integrator, sim.yaw_setpoint)]
        v_cmd = set_point_velocity(actions, sim.yaw, cfg)
        yaw_rate = YAW_SIGN[actions] * cfg.yaw_step / cfg.control_period
        wind = measured_wind(sim.velocity, sim.steady_wind + sim.wind, np.ones(1))
        predicted = predicted_paths(state, v_cmd, yaw_rate, wind, sim.nominal, sim.gains,
                                    cfg)[0, 4]
        straight = state[0][0] + v_cmd[0] * 0.5 + (state[1][0] - v_cmd[0]) * (
            1.0 - np.exp(-k * 0.5)) / k
        assert sim.step(actions).events[0] != EVENT_COLLISION
        assert np.array_equal(state[0], sim.path[:, 0])  # the prediction left the state alone
        guard.append(np.linalg.norm(sim.position[0] - predicted))
        linear.append(np.linalg.norm(sim.position[0] - straight))
    assert max(guard) < 0.05
    assert max(linear) > 0.5


def test_the_braking_model_predicts_where_the_quadrotor_stops():
    """From 6 m/s forward, a hover command: the guard's linear model of the velocity loop and
    the rigid-body quadrotor under the cascaded controller stop within 0.3 m of each other."""
    sim = _sim(_wall_city(), 0.0)
    sim.reset([0], [[5.0, 50.0, 10.0]], [0.0])
    for _ in range(4):
        sim.step(np.array([Action.FORWARD]))
    stop = stop_paths(sim.position.copy(), sim.velocity.copy(), loop_gains(sim.flight))[0, -1]
    for _ in range(8):
        sim.step(np.array([Action.HOVER]))
    assert np.linalg.norm(stop - sim.position[0]) < 0.3


@given(seed=st.integers(0, 2**16), length=st.floats(0.5, 30.0),
       cap=st.sampled_from([0.5, 2.0, 5.0]))
@example(seed=362, length=4.0, cap=5.0)  # the smallest sample 1.30x the true smallest
@settings(max_examples=40, deadline=None)
def test_path_clearance_is_the_geometrys_smallest_within_its_bound(seed, length, cap):
    """The smallest clearance along a path, and where the path first touches something."""
    city = generate_city("hard", seed=seed % 50)
    rng = np.random.default_rng(seed)
    start = rng.uniform([5, 5, 1], np.array(city.size) - [5, 5, 1])
    turns = start + np.cumsum(rng.normal(size=(4, 3)) * length / 4, axis=0)
    path = np.clip(np.vstack([start, turns]), 0.6, np.array(city.size) - 0.6)
    dense = clearance(city, dense_polyline(path), 0.5)
    truth = min(float(dense.min()), cap)
    (got,), (contact,) = path_clearance(SceneBatch.from_city(city), path[None], 0.5, cap,
                                        np.zeros(1), 0.01)
    assert got >= truth - 0.01  # a sampled point's clearance: never below the true minimum
    if truth >= 0:
        # samples at half the clearance: the true smallest is at least 3/4 of the smallest sample
        assert 0.75 * got <= truth + 0.02
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    if got >= 0:
        assert contact == math.inf
        return
    # Where it first touches: no later than the reference's first touching point (every
    # 5 mm) plus the march's floor, and not before a point the reference finds clear.
    j = int(contact)
    at = cum[j] + (contact - j) * (cum[min(j + 1, len(cum) - 1)] - cum[j])
    first = np.argmax(dense < 0.0) / (len(dense) - 1) * cum[-1] if (dense < 0.0).any() else None
    assert first is not None and first - 0.01 <= at <= first + 0.01 + 0.005


def test_it_needs_the_quadrotor_and_a_sane_distance():
    with pytest.raises(ValueError, match="collision_prevention need dynamics='quadrotor'"):
        FlightConfig(collision_prevention=1.5)
    with pytest.raises(ValueError, match="collision_prevention"):
        FlightConfig(dynamics="quadrotor", collision_prevention=-1.0)
