"""The procedural generator and the presets."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from uavdqn import City
from uavdqn.world import DIFFICULTIES, SceneBatch, generate_city, shortest_path
from uavdqn.world.generator import MIX_BASES, MIXED, random_spec, rounded_as_python
from uavdqn.world.geometry import obstacle_clearance
from uavdqn.world.sweep import sweep


def test_same_seed_same_city_other_seed_other_city():
    a = generate_city("medium", seed=5)
    assert generate_city("medium", seed=5).to_dict() == a.to_dict()
    assert generate_city("medium", seed=6).to_dict() != a.to_dict()


@pytest.mark.parametrize("difficulty", sorted(DIFFICULTIES))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_generated_routes_are_blocked_reachable_and_clear(difficulty, seed):
    city = generate_city(difficulty, seed=seed)
    spec = DIFFICULTIES[difficulty]
    assert City.from_dict(city.to_dict()) == city  # passes validation
    frac, _, _ = sweep(SceneBatch.from_city(city), np.array(city.start.position),
                       np.array(city.destination.position), spec.uav_radius)
    assert frac[0] < 1.0, "the straight line must be blocked"
    assert shortest_path(city, spec.uav_radius).reachable
    for p in (city.start.position, city.destination.position):
        assert obstacle_clearance(city, p)[0] >= spec.clearance
    diag = np.hypot(*city.size[:2])
    assert city.start_to_destination >= spec.min_separation * diag


def test_heights_and_crowns_vary():
    city = generate_city("hard", seed=3)
    heights = np.array([b.height for b in city.buildings])
    assert heights.min() < 10 and heights.max() > 35
    shapes = {t.crown.shape for t in city.trees}
    assert shapes == {"sphere", "cone"}
    assert len({round(t.height) for t in city.trees}) > 4


def test_density_grows_with_difficulty():
    def density(d):
        cities = [generate_city(d, seed=s) for s in range(3)]
        return np.mean([(len(c.buildings) + len(c.trees)) / (c.size[0] * c.size[1])
                        for c in cities])
    assert density("easy") < density("medium") < density("hard")


def test_paper_preset_is_the_papers_kind_of_task(paper):
    assert paper.size == (200.0, 200.0, 80.0) and paper.name == "paper"
    assert len(paper.buildings) >= 40 and len(paper.trees) >= 100
    assert paper.start_to_destination > 150
    frac, _, _ = sweep(SceneBatch.from_city(paper), np.array(paper.start.position),
                       np.array(paper.destination.position), 0.5)
    assert frac[0] < 1.0
    assert shortest_path(paper).reachable


def test_bad_spec_and_unknown_difficulty_are_refused():
    with pytest.raises(ValueError, match="unknown difficulty"):
        generate_city("nightmare", seed=0)
    with pytest.raises(ValueError, match="height_mix"):
        generate_city("easy", seed=0, height_mix=(0.5, 0.5, 0.5))
    with pytest.raises(ValueError, match="fixed cities"):
        City.preset("medium")


def test_mixed_draws_each_style_equally_often():
    rng = np.random.default_rng(12)
    n = 3000
    equal = sum(random_spec(rng).walls > 0 for _ in range(n))
    assert abs(equal / n - 1 / len(MIX_BASES)) < 0.04


def _digest(cities) -> str:
    """One SHA-256 over the cities' JSON (layout and route)."""
    h = hashlib.sha256()
    for c in cities:
        h.update(json.dumps(c.to_dict(), sort_keys=True).encode())
    return h.hexdigest()


def _draws() -> dict[str, str]:
    """The digest of each style's cities at seeds 0-1 and the judged seeds 20000-20002, and
    of the first cities the unseen-city env draws for its judged seed."""
    out = {d: _digest(generate_city(d, seed=s) for s in (0, 1, 20000, 20001, 20002))
           for d in [*sorted(DIFFICULTIES), MIXED]}
    env = gym.make_vec("uavdqn/RandomCity-v0", num_envs=4, difficulty="mixed")
    env.reset(seed=20000)
    out["RandomCity-v0 mixed, reset(seed=20000)"] = _digest(
        env.unwrapped.cities)
    env.close()
    return out


def test_the_same_seeds_draw_the_recorded_cities():
    """Every recorded result (docs/results.md) was judged on cities drawn from seeds: a change
    that draws other cities from the same seed makes them stale. ``tests/data/
    city_digests.json`` holds the draws' digests; a change meant to draw other cities must
    re-measure the results and then record the digests this test prints."""
    recorded = json.loads((Path(__file__).parent / "data" / "city_digests.json").read_text())
    drawn = _draws()
    assert drawn == recorded, json.dumps(drawn, indent=1)


def _same_doubles(got: list[float], values, ndigits: int) -> bool:
    want = [round(float(v), ndigits) for v in values]
    return all(type(g) is float and g == w and np.signbit(g) == np.signbit(w)
               for g, w in zip(got, want)) and len(got) == len(want)


@pytest.mark.parametrize("ndigits", [1, 2])
def test_rounding_in_numpy_gives_pythons_doubles_at_the_ties(ndigits):
    """The generator rounds whole columns as Python's ``round`` does, ties included: exact
    halves (0.125), decimals just off a half (2.675 is below 2.675), and a neighbourhood of
    doubles around each."""
    scale = 10 ** ndigits
    halves = (np.arange(-20000, 20000) + 0.5) / scale
    near = np.concatenate([np.nextafter(halves, np.inf), np.nextafter(halves, -np.inf), halves,
                           [2.675, 1.005, 0.125, 0.375, -0.0, 0.0, -0.004, 79.995]])
    assert _same_doubles(rounded_as_python(near, ndigits), near, ndigits)


@given(st.lists(st.floats(min_value=-1e5, max_value=1e5, allow_nan=False), max_size=50),
       st.sampled_from([1, 2]))
def test_rounding_in_numpy_gives_pythons_doubles(values, ndigits):
    """Any finite coordinate a city holds: the same doubles as ``round(v, ndigits)``."""
    assert _same_doubles(rounded_as_python(np.array(values, dtype=np.float64), ndigits),
                         values, ndigits)
