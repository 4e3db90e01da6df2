"""The scene batch the kernels read: the arena a vector env keeps against batches built anew."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from uavdqn.render.camera import CameraConfig, Renderer
from uavdqn.world import SceneBatch, generate_city
from uavdqn.world.generator import DIFFICULTIES, place_route
from uavdqn.world.scene import SceneArena


@pytest.fixture(scope="module")
def pool():
    """New cities of three styles and routes of one city (routes share its compiled parts)."""
    cities = [generate_city(d, seed=s) for d in ("easy", "medium", "hard") for s in range(4)]
    base = generate_city("medium", seed=9)
    rng = np.random.default_rng(0)
    routes = [place_route(base, DIFFICULTIES["medium"], rng, many=True) for _ in range(4)]
    return cities + [r for r in routes if r is not None]


def _scene(batch: SceneBatch, k: int) -> dict[str, np.ndarray]:
    """Scene k's arrays cut out of a batch, its indices made its own again."""
    p0, p1 = batch.prim_start[k], batch.prim_start[k + 1]
    c0, c1 = batch.cell_offset[k], batch.cell_offset[k + 1]
    i0, i1 = batch.cell_start[c0], batch.cell_start[c1]
    out = {f: getattr(batch, f)[p0:p1] for f in ("ptype", "params", "kind", "owner", "aabb",
                                                   "tint")}
    out.update({f: getattr(batch, f)[k:k + 1] for f in ("bounds", "dest", "max_height",
                                                          "grid_cell", "grid_n")})
    out.update(cell_max_height=batch.cell_max_height[c0:c1],
               cell_start=batch.cell_start[c0:c1 + 1] - i0,
               cell_items=batch.cell_items[i0:i1] - p0)
    return out


def test_every_slot_flies_its_own_citys_scene_as_the_slots_change_city(pool):
    """Slots changing city a few at a time, the same city in several slots, cities coming
    back: each slot's scene in the arena is its city's own compiled scene, through appends
    and rebuilds."""
    rng = np.random.default_rng(1)
    arena = SceneArena()
    cities = [pool[j] for j in rng.integers(len(pool), size=8)]
    rebuilt = appended = 0
    for _ in range(200):
        change = rng.random(8) < 0.3
        cities = [pool[rng.integers(len(pool))] if ch else c for c, ch in zip(cities, change)]
        before = arena.batch
        room = arena._room.get("bounds")
        index = arena.place(cities)
        rebuilt += arena._room.get("bounds") is not room
        appended += arena.batch is not before and arena._room.get("bounds") is room
        assert arena.batch is not None
        for city, k in zip(cities, index):
            own = SceneBatch.from_city(city)
            for f, a in _scene(arena.batch, int(k)).items():
                b = getattr(own, f)
                assert np.array_equal(a, b) and a.dtype == b.dtype, f
        assert len({int(k) for k in index}) == len({id(c) for c in cities})
    assert rebuilt >= 2 and appended >= 20


def test_the_arena_renders_what_a_batch_built_anew_renders(pool):
    """The same cameras in the same cities: the same pixels as the batch of those cities
    concatenated anew (what the env built every step before)."""
    rng = np.random.default_rng(2)
    arena = SceneArena()
    renderer = Renderer(CameraConfig(width=42, height=42, fov_deg=180,
                                     projection="cylindrical"))
    cities = [pool[j] for j in rng.integers(len(pool), size=16)]
    for _ in range(20):
        cities = [pool[rng.integers(len(pool))] if rng.random() < 0.3 else c for c in cities]
        index = arena.place(cities)
        unique = list({id(c): c for c in cities}.values())
        fresh = SceneBatch.from_cities(unique)
        fresh_of = np.array([next(j for j, u in enumerate(unique) if u is c) for c in cities])
        size = np.array([c.size for c in cities])
        pos = rng.uniform(1.0, size - 1.0)
        yaw = rng.uniform(-np.pi, np.pi, len(cities))
        for mode in ("gray", "depth"):
            got = renderer.render(arena.batch, pos, yaw, scene_of=index, mode=mode)
            want = renderer.render(fresh, pos, yaw, scene_of=fresh_of, mode=mode)
            np.testing.assert_array_equal(got, want)


def test_a_batch_concatenated_keeps_each_scene(pool):
    """The reference above: a concatenated batch cuts back into its scenes."""
    batch = SceneBatch.from_cities(pool[:5])
    for k, city in enumerate(pool[:5]):
        own = dataclasses.asdict(SceneBatch.from_city(city))
        for f, a in _scene(batch, k).items():
            np.testing.assert_array_equal(a, own[f])
