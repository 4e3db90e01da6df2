"""Property tests: flights at full speed never end inside an obstacle or pass through one."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from reference import clearance, dense_polyline, polygon_city
from uavdqn import City
from uavdqn.sim import FlightConfig, FlightSim
from uavdqn.sim.reward import EVENT_COLLISION
from uavdqn.world import SceneBatch, generate_city

CITIES = {"tiny": City.preset("tiny"), "hard": generate_city("hard", seed=11),
          "polygons": polygon_city()}


@given(
    city_name=st.sampled_from(sorted(CITIES)),
    start=st.tuples(st.floats(0.02, 0.98), st.floats(0.02, 0.98), st.floats(0.05, 0.6)),
    yaw=st.floats(-math.pi, math.pi),
    actions=st.lists(st.integers(0, 8), min_size=5, max_size=40),
    dynamics=st.sampled_from(["kinematic", "inertial", "quadrotor"]),
    speed=st.floats(2.0, 12.0),
)
def test_random_flights_never_penetrate(city_name, start, yaw, actions, dynamics, speed):
    city = CITIES[city_name]
    flight = FlightConfig(speed=speed, climb_speed=speed / 2, dynamics=dynamics,
                          radius=0.4, max_accel=30.0)
    p = np.array(start) * np.array(city.size)
    if clearance(city, p[None], flight.radius)[0] <= 0:
        return  # hypothesis drew a start inside something: not a flight
    sim = FlightSim(1, SceneBatch.from_city(city), flight)
    sim.reset([0], [p], [yaw])
    for a in actions:
        before = sim.position[0].copy()
        out = sim.step(np.array([a]))
        after = sim.position[0].copy()
        assert clearance(city, after[None], flight.radius)[0] >= -1e-9, "ended inside"
        flown = dense_polyline(sim.path[0], out.travelled[0]) if dynamics == "quadrotor" else \
            before + np.linspace(0, 1, 600)[:, None] * (after - before)
        path_clear = clearance(city, flown, flight.radius)
        assert path_clear.min() >= -flight.collision_min_step - 1e-9, "passed through"
        if out.events[0] == EVENT_COLLISION:
            break


def _single_tree_city(trunk_radius: float) -> City:
    return City.from_dict({
        "format": "uavdqn.city/1", "name": "one-tree", "size": [60.0, 20.0, 20.0],
        "buildings": [{"center": [45.0, 10.0], "size": [0.2, 12.0], "height": 15.0}],
        "trees": [{"position": [20.0, 10.0], "trunk_radius": trunk_radius, "trunk_height": 8.0,
                   "crown": {"shape": "cone", "radius": 0.5, "base_z": 8.0, "top_z": 10.0}}],
        "start": {"position": [5.0, 10.0, 3.0], "yaw_deg": 0.0},
        "destination": {"position": [55.0, 10.0, 3.0], "radius": 1.0},
    })


@pytest.mark.parametrize("step_len", [2.0, 5.0, 13.0])
def test_a_thin_trunk_and_a_thin_wall_cannot_be_tunnelled(step_len):
    city = _single_tree_city(0.03)
    flight = FlightConfig(speed=step_len / 0.5, radius=0.05)
    sim = FlightSim(1, SceneBatch.from_city(city), flight)
    sim.reset([0], [[5.0, 10.0, 3.0]], [0.0])
    for _ in range(20):
        out = sim.step(np.array([1]))
        if out.terminated[0]:
            break
    assert out.events[0] == EVENT_COLLISION
    assert out.hit[0] == 2  # tree
    assert 19.9 - 0.05 - 0.01 <= sim.position[0, 0] <= 20.0 - 0.03 - 0.05 + 1e-9
    # now around the tree at the wall (0.2 m thick)
    sim.reset([0], [[25.0, 10.0, 3.0]], [0.0])
    for _ in range(20):
        out = sim.step(np.array([1]))
        if out.terminated[0]:
            break
    assert out.hit[0] == 1 and sim.position[0, 0] <= 44.9 - 0.05 + 1e-9


@pytest.mark.parametrize("step_len", [2.0, 5.0, 13.0])
def test_a_thin_diagonal_polygon_wall_cannot_be_tunnelled(step_len):
    """The polygon city's wall from (30, 5) to (45.4, 20) is 0.28 m thick, at 45 degrees."""
    city = polygon_city()
    flight = FlightConfig(speed=step_len / 0.5, radius=0.05)
    sim = FlightSim(1, SceneBatch.from_city(city), flight)
    sim.reset([0], [[40.0, 5.0, 3.0]], [math.radians(135)])  # towards the wall's face
    for _ in range(20):
        out = sim.step(np.array([1]))
        if out.terminated[0]:
            break
    assert out.events[0] == EVENT_COLLISION and out.hit[0] == 1
    x, y = sim.position[0, :2]
    gap = (x - y - 25.4) / math.sqrt(2)  # distance from the wall's face x - y = 25.4
    assert 0.05 - 1e-9 <= gap <= 0.05 + 0.02, gap


def test_diagonal_corner_cut_is_a_collision():
    city = City.from_dict({
        "format": "uavdqn.city/1", "name": "corner", "size": [40.0, 40.0, 20.0],
        "buildings": [{"center": [20.0, 20.0], "size": [10.0, 10.0], "height": 10.0}],
        "trees": [], "start": {"position": [5.0, 5.0, 3.0]},
        "destination": {"position": [35.0, 35.0, 3.0], "radius": 1.0}})
    sim = FlightSim(1, SceneBatch.from_city(city), FlightConfig(speed=20.0, radius=0.3))
    # heading 45 degrees, the segment grazes the corner (15, 15) by less than the radius
    sim.reset([0], [[10.0, 10.2, 3.0]], [math.radians(45)])
    out = sim.step(np.array([1]))
    assert out.events[0] == EVENT_COLLISION and out.hit[0] == 1
