"""Cities built ahead in worker processes (``city_workers``): the same episodes, bit for bit."""

from __future__ import annotations

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest

from run_record import assert_same as _same
from uavdqn.dqn.config import TrainConfig
from uavdqn.envs.prefetch import CityPrefetcher, build_city
from uavdqn.world.planner import _UNSEEN, cost_to_go

SHIPPED = TrainConfig.load("random-city").env_kwargs


def _fly(workers, steps=60, num=6, seeds=(3,), env_id="uavdqn/RandomCity-v0", **kwargs):
    """Every observation, reward and info of a forward-heavy random flight, the prefetcher's
    counts, and the cities flown last. The prefetcher is waited for before each step, so its
    cities are always ready: the test checks what a hit gives, not the machine's speed."""
    kw = {**SHIPPED, "width": 16, "height": 16, "max_steps": 8, **kwargs}
    if env_id != "uavdqn/RandomCity-v0":
        kw.pop("difficulty", None)
    envs = gym.make_vec(env_id, num_envs=num, city_workers=workers, **kw)
    rng = np.random.default_rng(0)
    out = []
    for seed in seeds:  # a second seed re-seeds every slot in the middle of the run
        out.append(envs.reset(seed=seed))
        for _ in range(steps):
            ahead = envs.unwrapped._task._prefetch
            if ahead is not None:
                assert ahead.wait(60.0)
            actions = np.where(rng.uniform(size=num) < 0.7, 1, rng.integers(0, 9, size=num))
            out.append(envs.step(actions))
    ahead = envs.unwrapped._task._prefetch
    counts = (ahead.hits, ahead.misses) if ahead is not None else (0, 0)
    cities = envs.unwrapped.cities
    envs.close()
    return out, counts, cities


@pytest.mark.parametrize("kwargs", [{}, {"difficulty": "mixed", "progress": "euclidean"}])
def test_cities_built_ahead_fly_the_episodes_built_at_the_reset(kwargs):
    base, _, cities_base = _fly(0, seeds=(3, 11), **kwargs)
    ahead, (hits, misses), cities_ahead = _fly(1, seeds=(3, 11), **kwargs)
    _same(base, ahead)
    assert [c.to_dict() for c in cities_base] == [c.to_dict() for c in cities_ahead]
    # the episodes reset many times, and only the first reset and the re-seeded ones build
    # their own cities
    assert hits > 50 and misses <= 6


def test_a_slot_whose_generator_drew_since_its_reset_builds_its_own_city():
    """A city built ahead from the state after the reset is not the one a slot whose generator
    drew since draws next, and is not taken."""
    def fly(workers):
        envs = gym.make_vec("uavdqn/RandomCity-v0", num_envs=4, city_workers=workers,
                            **{**SHIPPED, "width": 16, "height": 16, "max_steps": 6})
        task = envs.unwrapped._task
        out = [envs.reset(seed=3)]
        for _ in range(30):
            if task._prefetch is not None:
                assert task._prefetch.wait(60.0)
            for rng in task.rngs:  # what a draw during the episode would do
                rng.random()
            out.append(envs.step(np.ones(4, dtype=np.int64)))
        counts = (task._prefetch.hits, task._prefetch.misses) if workers else None
        envs.close()
        return out, counts

    base, _ = fly(0)
    ahead, (hits, misses) = fly(1)
    _same(base, ahead)
    assert hits == 0 and misses > 10


@pytest.mark.parametrize("kwargs, named", [
    ({"dynamics": "inertial", "wind_gust_std": 1.0}, "wind_gust_std"),
    ({"realism": "field"}, "depth_noise, pixel_dropout, gps_noise_std, odometry_drift"),
])
def test_workers_are_refused_where_the_episodes_draw_from_the_slot_generator(kwargs, named):
    """Gusts and sensor errors draw every step: no city built ahead would be taken, so the
    option is refused in one line, before any worker starts."""
    with pytest.raises(ValueError, match="set city_workers=0") as info:
        gym.make_vec("uavdqn/RandomCity-v0", num_envs=2, city_workers=1, **SHIPPED, **kwargs)
    assert f"({named})" in str(info.value) and "\n" not in str(info.value)


def test_a_quadrotor_without_gusts_takes_cities_built_ahead():
    """Its airframe and steady wind are drawn at the reset, before the next city starts."""
    kw = {"dynamics": "quadrotor", "randomize_airframe": 0.2, "randomize_wind": True,
          "wind_speed": 4.0, "wind_gust_std": 0.0}
    base, _, _ = _fly(0, steps=20, **kw)
    ahead, (hits, misses), _ = _fly(1, steps=20, **kw)
    _same(base, ahead)
    assert hits > 10 and misses <= 6


def test_a_single_env_takes_cities_built_ahead():
    kw = {**SHIPPED, "width": 16, "height": 16, "max_steps": 5}

    def episodes(workers):
        env = gym.make("uavdqn/RandomCity-v0", city_workers=workers, **kw)
        out = [env.reset(seed=5)]
        for _ in range(6):
            ahead = env.unwrapped._task._prefetch
            if ahead is not None:
                assert ahead.wait(60.0)
            out.append(env.reset())
            out += [env.step(0) for _ in range(3)]  # hovering never ends the episode
        counts = (ahead.hits, ahead.misses) if ahead is not None else None
        env.close()
        return out, counts

    base, _ = episodes(0)
    ahead, (hits, _) = episodes(1)
    _same(base, ahead)
    assert hits >= 5


def test_closing_the_env_stops_its_workers():
    envs = gym.make_vec("uavdqn/RandomCity-v0", num_envs=2, city_workers=2, width=16, height=16)
    envs.reset(seed=0)
    workers = envs.unwrapped._task._prefetch._workers
    assert len(workers) == 2 and all(w.process.poll() is None for w in workers)
    envs.close()
    assert all(w.process.wait(timeout=10) is not None for w in workers)


def test_a_fixed_city_and_route_starts_no_workers():
    envs = gym.make_vec("uavdqn/PaperCity-v0", num_envs=2, city_workers=1)
    envs.reset(seed=0)
    assert envs.unwrapped._task._prefetch is None
    envs.close()


@pytest.mark.parametrize("kwargs", [{}, {"progress": "euclidean"}])
def test_random_routes_built_ahead_fly_the_episodes_drawn_at_the_reset(kwargs):
    """A fixed city's random routes come back from the worker without the city's buildings,
    trees or compiled geometry, and take this process's: the same episodes, and every route
    shares its city's parts as one drawn here does."""
    routes = {"env_id": "uavdqn/PaperCity-v0", "route": "random", "goal_vector": True, **kwargs}
    base, _, cities_base = _fly(0, seeds=(3, 11), **routes)
    ahead, (hits, misses), cities_ahead = _fly(1, seeds=(3, 11), **routes)
    _same(base, ahead)
    assert [c.to_dict() for c in cities_base] == [c.to_dict() for c in cities_ahead]
    assert hits > 50 and misses <= 6
    first = cities_ahead[0]
    for city in cities_ahead:
        assert city.buildings is first.buildings and city.trees is first.trees
        assert city.route_shared()[("geometry",)] is first.route_shared()[("geometry",)]


def test_a_route_missing_a_part_here_is_built_here():
    """A route whose field names a grid this process has not derived is not taken (the reset
    builds the route itself and derives the grid on the way)."""
    import dataclasses

    from uavdqn.envs import prefetch
    from uavdqn.world.city import City

    task_env = gym.make("uavdqn/PaperCity-v0", route="random")
    spec = task_env.unwrapped._task._route_spec
    task_env.close()
    # two equal cities, each with its own derived values (as in two processes)
    elsewhere, here = (dataclasses.replace(City.preset("paper")) for _ in range(2))
    rng = np.random.default_rng(2)
    route = prefetch.build_route(elsewhere, spec, 0.5, True, rng)
    data = prefetch._dumps((route, rng.bit_generator.state), elsewhere)
    with pytest.raises(KeyError):
        prefetch._loads(data, here)  # nothing derived here yet
    prefetch.build_route(here, spec, 0.5, True, np.random.default_rng(9))
    copy, _ = prefetch._loads(data, here)
    assert copy.to_dict() == route.to_dict() and copy.buildings is here.buildings
    points = np.random.default_rng(1).uniform([1, 1, 1], np.subtract(here.size, 1), (40, 3))
    np.testing.assert_array_equal(cost_to_go(copy, 0.5)(points), cost_to_go(route, 0.5)(points))


def test_a_cost_to_go_field_crosses_processes_as_it_was():
    """A field travels with only the voxels its search reached; rebuilt, it looks up and goes
    on expanding exactly as the original."""
    rng = np.random.default_rng(7)
    city = build_city("medium", 0.5, True, rng)
    field = cost_to_go(city, 0.5)
    copy = pickle.loads(pickle.dumps(field))
    np.testing.assert_array_equal(copy._pos, field._pos)  # reached, open (where) and closed
    reached = field._pos != _UNSEEN  # the costs of the rest mean nothing
    np.testing.assert_array_equal(copy._g[reached], field._g[reached])
    points = np.random.default_rng(1).uniform([1, 1, 1], np.subtract(city.size, 1), (50, 3))
    np.testing.assert_array_equal(copy(points), field(points))
    np.testing.assert_array_equal(copy.g, field.g)


def test_bad_worker_counts_are_refused_naming_the_range():
    for bad in (-1, 65, 1.5, True):
        with pytest.raises(ValueError, match="city_workers must be an integer"):
            gym.make("uavdqn/RandomCity-v0", city_workers=bad)


def test_a_worker_that_cannot_start_leaves_the_resets_to_build(monkeypatch):
    import uavdqn.envs.prefetch as prefetch

    def fail(*args, **kwargs):
        raise OSError("no interpreter")

    monkeypatch.setattr(prefetch.subprocess, "Popen", fail)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ahead = CityPrefetcher(1, ("city", "medium", 0.5, True))
    assert any("could not start a worker" in str(w.message) for w in caught)
    rng = np.random.default_rng(0)
    ahead.submit(0, rng)
    assert ahead.take(0, rng) is None
    ahead.close()
