"""The flight simulator: actions, dynamics, reward table, batching."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavdqn.sim import Action, FlightConfig, FlightSim, RewardConfig
from uavdqn.sim.reward import EVENT_NAMES
from uavdqn.world import SceneBatch


def _sim(city, n=1, **flight):
    return FlightSim(n, SceneBatch.from_city(city), FlightConfig(**flight))


@pytest.mark.parametrize(("action", "delta"), [
    (Action.HOVER, (0, 0, 0)), (Action.FORWARD, (0, 3, 0)), (Action.BACKWARD, (0, -3, 0)),
    (Action.LEFT, (-3, 0, 0)), (Action.RIGHT, (3, 0, 0)), (Action.UP, (0, 0, 2)),
    (Action.DOWN, (0, 0, -2))])
def test_translations_are_in_the_body_frame(tiny, action, delta):
    sim = _sim(tiny)
    start = np.array([8.0, 8.0, 5.0])
    sim.reset([0], [start], [math.pi / 2])  # facing +y: left is -x
    sim.step(np.array([action]))
    np.testing.assert_allclose(sim.position[0] - start, delta, atol=1e-12)


def test_yaw_actions_turn_one_step_clockwise_and_counter_clockwise(tiny):
    sim = _sim(tiny, yaw_step_deg=15.0)
    sim.reset([0], [[8.0, 8.0, 5.0]], [0.0])
    out = sim.step(np.array([Action.YAW_CW]))
    assert sim.yaw[0] == pytest.approx(-math.radians(15))
    assert EVENT_NAMES[out.events[0]] == "idle" and out.rewards[0] == 0
    sim.step(np.array([Action.YAW_CCW]))
    sim.step(np.array([Action.YAW_CCW]))
    assert sim.yaw[0] == pytest.approx(math.radians(15))
    np.testing.assert_allclose(sim.position[0], [8, 8, 5])


def test_reward_table_of_the_paper(tiny):
    sim = _sim(tiny)
    sim.reset([0], [tiny.start.position], [0.0])
    assert sim.step(np.array([Action.FORWARD])).rewards[0] == 1.0
    assert sim.step(np.array([Action.BACKWARD])).rewards[0] == -2.0
    assert sim.step(np.array([Action.HOVER])).rewards[0] == 0.0
    assert _crash_then_arrive(sim, tiny, steps=10) == (-20.0, 20.0)


def _crash_then_arrive(sim, tiny, steps: int) -> tuple[float, float]:
    """Fly forward into the tiny city's building within ``steps`` steps, then arrive from 4 m
    before the destination; the two terminal rewards, checked to be what their events say."""
    for _ in range(steps):
        out = sim.step(np.array([Action.FORWARD]))
        if out.terminated[0]:
            break
    assert EVENT_NAMES[out.events[0]] == "collision"
    crash = out.rewards[0]
    d = np.array(tiny.destination.position)
    sim.reset([0], [d - [4.0, 0, 0]], [0.0])
    out = sim.step(np.array([Action.FORWARD]))
    assert EVENT_NAMES[out.events[0]] == "destination" and out.terminated[0]
    return crash, out.rewards[0]


def test_reward_values_are_configurable(tiny):
    reward = RewardConfig(closer=0.5, farther=-1.0, collision=-7.0, destination=9.0, idle=-0.1)
    sim = FlightSim(1, SceneBatch.from_city(tiny), reward=reward)
    sim.reset([0], [tiny.start.position], [0.0])
    got = [sim.step(np.array([a])).rewards[0] for a in (1, 2, 0)]
    assert got == [0.5, -1.0, -0.1]


def test_difference_shaping_pays_the_distance_gained_not_the_number_of_steps(tiny):
    reward = RewardConfig(shaping="difference", idle=-0.5)
    sim = FlightSim(1, SceneBatch.from_city(tiny), reward=reward)
    dest = np.array(tiny.destination.position)
    start = dest - [12.0, 0.0, 0.0]
    sim.reset([0], [start], [0.0])  # facing the destination
    straight = sim.step(np.array([Action.FORWARD])).rewards[0]
    assert straight == pytest.approx(1.0)  # one full step gained
    sim.reset([0], [start], [0.0])
    strafe = sim.step(np.array([Action.LEFT])).rewards[0]
    assert EVENT_NAMES[sim.step(np.array([Action.HOVER])).events[0]] == "idle"
    sim.reset([0], [start], [math.radians(45)])  # a diagonal: less gained, less paid
    diagonal = sim.step(np.array([Action.FORWARD])).rewards[0]
    d1 = np.linalg.norm(start + 3 * np.array([math.cos(math.pi / 4), math.sin(math.pi / 4), 0])
                        - dest)
    assert diagonal == pytest.approx((12.0 - d1) / 3.0)
    assert 0 < diagonal < straight
    assert strafe == pytest.approx((12.0 - math.hypot(12.0, 3.0)) / 3.0)  # farther: negative
    # the table pays the diagonal like the straight step
    table = FlightSim(1, SceneBatch.from_city(tiny))
    table.reset([0], [start], [math.radians(45)])
    assert table.step(np.array([Action.FORWARD])).rewards[0] == 1.0


def test_difference_shaping_leaves_idle_collision_and_arrival_to_the_table(tiny):
    reward = RewardConfig(shaping="difference", idle=-0.5)
    sim = FlightSim(1, SceneBatch.from_city(tiny), reward=reward)
    sim.reset([0], [tiny.start.position], [0.0])
    assert sim.step(np.array([Action.YAW_CW])).rewards[0] == -0.5
    assert _crash_then_arrive(sim, tiny, steps=20) == (-20.0, 20.0)


def test_passing_through_the_destination_within_a_step_counts(tiny):
    sim = _sim(tiny, speed=20.0)  # 10 m per step, destination radius 2.5
    d = np.array(tiny.destination.position)
    sim.reset([0], [d - [5.0, 0, 0]], [0.0])
    out = sim.step(np.array([Action.FORWARD]))
    assert EVENT_NAMES[out.events[0]] == "destination"


def test_batch_equals_single_uavs(paper, rng):
    n = 8
    batch = _sim(paper, n)
    singles = [_sim(paper) for _ in range(n)]
    starts = np.array(paper.start.position) + rng.uniform(-2, 2, size=(n, 3))
    yaws = rng.uniform(-3, 3, n)
    batch.reset(range(n), starts, yaws)
    for i, s in enumerate(singles):
        s.reset([0], [starts[i]], [yaws[i]])
    for _ in range(30):
        acts = rng.integers(0, 9, n)
        out = batch.step(acts)
        for i, s in enumerate(singles):
            o = s.step(acts[i:i + 1])
            np.testing.assert_array_equal(s.position[0], batch.position[i])
            assert o.rewards[0] == out.rewards[i] and o.events[0] == out.events[i]


def test_inertial_dynamics_track_the_set_point_with_lag(tiny):
    sim = _sim(tiny, dynamics="inertial", speed=4.0, time_constant=0.5, max_accel=100.0)
    sim.reset([0], [[5.0, 10.0, 5.0]], [0.0])
    steps = []
    for _ in range(6):
        x0 = sim.position[0, 0]
        sim.step(np.array([Action.FORWARD]))
        steps.append(sim.position[0, 0] - x0)
    assert steps[0] < steps[-1] <= 2.0 + 1e-9  # accelerates towards 4 m/s * 0.5 s
    assert steps[-1] == pytest.approx(2.0, rel=0.05)


def test_noise_needs_inertial_dynamics():
    with pytest.raises(ValueError, match="inertial"):
        FlightConfig(wind_gust_std=1.0)


@pytest.mark.parametrize(("field", "value"), [("speed", 0.0), ("radius", -1.0),
                                              ("dynamics", "warp"), ("yaw_step_deg", float("nan"))])
def test_bad_flight_config_is_refused_with_the_field_named(field, value):
    with pytest.raises(ValueError, match=field):
        FlightConfig(**{field: value})
