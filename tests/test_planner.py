"""The occupancy grid and the shortest-path planner."""

from __future__ import annotations

import heapq
import itertools
import math

import numpy as np
import pytest

from reference import inside_polygon, polygon_city, sample_surface
from uavdqn import City
from uavdqn.world import OccupancyGrid, SceneBatch, cost_to_go, generate_city, shortest_path
from uavdqn.world.city import Destination, Pose
from uavdqn.world.geometry import city_primitives, distances_to_obstacles
from uavdqn.world.planner import (
    _OFFSETS,
    _UNSEEN,
    CostToGo,
    _connect,
    _one_cluster,
    free_components,
    grid_search,
    route_reachable,
)
from uavdqn.world.sweep import sweep


def _python_dijkstra(blocked, res, src, dst):
    nx, ny, nz = blocked.shape
    dist = {src: 0.0}
    heap = [(0.0, src)]
    while heap:
        d, (i, j, k) = heapq.heappop(heap)
        if (i, j, k) == dst:
            return d
        if d > dist[(i, j, k)]:
            continue
        for a, b, c in itertools.product((-1, 0, 1), repeat=3):
            if (a, b, c) == (0, 0, 0):
                continue
            n = (i + a, j + b, k + c)
            if not (0 <= n[0] < nx and 0 <= n[1] < ny and 0 <= n[2] < nz) or blocked[n]:
                continue
            nd = d + res * math.sqrt(a * a + b * b + c * c)
            if nd < dist.get(n, math.inf):
                dist[n] = nd
                heapq.heappush(heap, (nd, n))
    return math.inf


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_astar_is_optimal_against_a_plain_dijkstra(seed):
    rng = np.random.default_rng(seed)
    blocked = rng.random((9, 8, 5)) < 0.3
    blocked[0, 0, 0] = blocked[8, 7, 4] = False
    flat = lambda i, j, k: (i * 8 + j) * 5 + k  # noqa: E731
    g, _ = grid_search(blocked, 1.5, np.array([flat(0, 0, 0)]), np.zeros(1), flat(8, 7, 4),
                       _OFFSETS)
    expected = _python_dijkstra(blocked, 1.5, (0, 0, 0), (8, 7, 4))
    assert g[flat(8, 7, 4)] == pytest.approx(expected)
    field, _ = grid_search(blocked, 1.5, np.array([flat(0, 0, 0)]), np.zeros(1), -1, _OFFSETS)
    assert field[flat(8, 7, 4)] == pytest.approx(expected)


def _on_demand(blocked, res, sources, costs, aim):
    """An on-demand field over a bare grid (no city): what ``cost_to_go`` builds."""
    grid = OccupancyGrid(blocked=blocked, resolution=res, inflate=0.0)
    return CostToGo(grid, sources, costs, aim)


@pytest.mark.parametrize("seed", range(8))
def test_on_demand_field_gives_the_heap_dijkstra_costs_bit_for_bit(seed):
    """The cost-to-go's A*-ordered, on-demand field against the heap Dijkstra over the whole
    grid, on random grids with several sources at several costs, voxel sizes that are not
    powers of two and aims anywhere (outside the grid too): every cost a lookup has closed is
    already the final one, the costs looked up do not depend on what was looked up before
    (each lookup aims the search at its own points, so several lookups in turn re-aim it),
    and the completed field is the same array."""
    rng = np.random.default_rng(seed)
    for _ in range(50):
        shape = tuple(int(n) for n in rng.integers(1, 12, 3))
        blocked = rng.random(shape) < rng.uniform(0.0, 0.6)
        res = float(rng.choice([0.7, 1.0, 1.5, 2.0, 3.3]))
        sources = rng.integers(0, blocked.size, int(rng.integers(1, 5)))
        costs = rng.uniform(0.0, 5 * res, len(sources))
        heap, _ = grid_search(blocked, res, sources, costs, -1, _OFFSETS)
        aim = rng.uniform(-2.0, np.multiply(shape, res) + 2.0)
        field = _on_demand(blocked, res, sources, costs, aim)
        points = rng.uniform(-res, np.multiply(shape, res) + res, (4, 3, 3))
        looked = [field(p) for p in points]
        closed, reached = field.closed, field._pos != _UNSEEN  # a cost is kept once reached
        assert np.array_equal(field._g[closed & reached], heap[closed & reached])
        assert np.isinf(heap[closed & ~reached]).all()
        completed = _on_demand(blocked, res, sources, costs, aim)
        assert np.array_equal(completed.g.ravel(), heap)  # completed before it looks up
        for p, costs_there in zip(points, looked):
            assert np.array_equal(costs_there, completed(p))
        assert np.array_equal(field.g.ravel(), heap)
        assert np.isfinite(heap).sum() >= 1 or blocked.ravel()[sources].all()


def test_on_demand_field_expands_little_of_a_city_near_its_route():
    """A lookup at the start expands a few per cent of a medium city's grid, and the costs
    there are those of the whole field."""
    city = generate_city("medium", seed=3)
    field = cost_to_go(city)
    path = shortest_path(city)
    near = field(path.waypoints)
    assert field.expanded < 0.25
    whole = _on_demand(field.grid.blocked, field.grid.resolution, *_sources(city),
                       np.asarray(city.start.position))
    assert np.isfinite(whole.g).any()  # completed before the lookups
    np.testing.assert_array_equal(whole(path.waypoints), near)


def _sources(city):
    grid = OccupancyGrid.from_city(city, 2.0, 0.5)
    return _connect(grid, SceneBatch.from_city(city), np.asarray(city.destination.position), 0.5)


def _python_components(blocked):
    """Each free voxel's component by a plain breadth-first flood over the 26 neighbours."""
    label = np.full(blocked.shape, -1)
    shape = blocked.shape
    for seed in itertools.product(*map(range, shape)):
        if blocked[seed] or label[seed] >= 0:
            continue
        name = int(np.ravel_multi_index(seed, shape))
        label[seed], queue = name, [seed]
        while queue:
            i, j, k = queue.pop()
            for a, b, c in itertools.product((-1, 0, 1), repeat=3):
                n = (i + a, j + b, k + c)
                if all(0 <= n[d] < shape[d] for d in range(3)) and not blocked[n] \
                        and label[n] < 0:
                    label[n] = name
                    queue.append(n)
    return label.ravel()


@pytest.mark.parametrize("seed", range(3))
def test_free_components_match_a_flood_fill(seed):
    """The labels against a breadth-first flood, on random grids dense enough to split into
    many components, and on grids of tall columns with horizontal slabs (runs along z that
    meet their neighbours' only at a corner or an edge): the same partition, each component
    named by its first voxel in flat order, as the flood names it."""
    rng = np.random.default_rng(seed)
    for case in range(60):
        if case % 2:
            shape = tuple(int(n) for n in rng.integers(1, 10, 3))
            blocked = rng.random(shape) < rng.uniform(0.3, 0.9)
        else:
            shape = (*(int(n) for n in rng.integers(1, 8, 2)), int(rng.integers(1, 30)))
            slabs = rng.random(shape[2]) < rng.uniform(0.1, 0.5)
            blocked = (rng.random(shape) < rng.uniform(0.0, 0.3)) | slabs \
                | (rng.random(shape[:2])[:, :, None] < rng.uniform(0.0, 0.5))
            blocked ^= rng.random(shape) < 0.05
        labels, expected = free_components(blocked), _python_components(blocked)
        np.testing.assert_array_equal(labels, expected)


@pytest.mark.parametrize("cluster", [True, False], ids=["field", "split-destination-a-star"])
def test_route_reachable_answers_as_the_a_star_search(cluster, monkeypatch):
    """On random routes of every style, unreachable ones among them, the cost-to-go field
    (or A*, where the destination's voxels are not one cluster) and the components give the
    A* search's verdict, so the cities and routes drawn are the ones drawn before."""
    from uavdqn.world import planner
    from uavdqn.world.generator import DIFFICULTIES, _draw_point

    if not cluster:
        monkeypatch.setattr(planner, "_one_cluster", lambda voxels, shape: False)

    rng = np.random.default_rng(0)
    verdicts = []
    for i in range(40):
        style = ["forest", "walls", "hard", "medium"][i % 4]
        city, spec = generate_city(style, seed=i), DIFFICULTIES[style]
        for _ in range(3):
            a, b = _draw_point(rng, spec, city), _draw_point(rng, spec, city)
            if a is None or b is None:
                continue
            routed = city.with_route(Pose(position=a), Destination(position=b))
            expected = shortest_path(routed, spec.uav_radius, spec.planner_resolution).reachable
            for label in (False, True):  # a search on an unlabelled layout, then the labels
                assert route_reachable(routed, spec.uav_radius, spec.planner_resolution,
                                       label=label) == expected
            verdicts.append(expected)
    assert verdicts.count(False) >= 2 and verdicts.count(True) >= 50



@pytest.mark.parametrize("seed", range(6))
def test_one_cluster_against_a_flood_fill(seed):
    """The route check trusts the cost-to-go field only where the destination's voxels are
    one chain of grid neighbours: checked against a flood fill over 26-neighbours."""
    rng = np.random.default_rng(seed)
    shape = (6, 5, 4)
    for _ in range(50):
        cube = rng.uniform(size=shape) < rng.uniform(0.05, 0.5)
        voxels = np.flatnonzero(cube)
        if len(voxels) == 0:
            continue
        seen, todo = {tuple(np.argwhere(cube)[0])}, [tuple(np.argwhere(cube)[0])]
        while todo:
            x, y, z = todo.pop()
            for d in itertools.product((-1, 0, 1), repeat=3):
                n = (x + d[0], y + d[1], z + d[2])
                if all(0 <= n[a] < shape[a] for a in range(3)) and cube[n] and n not in seen:
                    seen.add(n)
                    todo.append(n)
        assert _one_cluster(voxels, shape) == (len(seen) == len(voxels))


@pytest.mark.parametrize("seed", [11, 12, 13, 14])
def test_a_new_citys_route_check_costs_nothing_beyond_the_starts_lookup(seed):
    """The first route check of a new city searches the route's own cost-to-go field, and
    stops at the first voxel of the start it closes: the env's lookup at the start resumes
    it, and the two close exactly the voxels that the lookup alone closes in a fresh field."""
    city = generate_city("medium", seed=seed)
    assert city.has_derived(("cost_to_go", 0.5, 2.0))
    field = cost_to_go(city)
    assert field.expanded > 0.0
    start = np.array(city.start.position)
    fresh = _on_demand(field.grid.blocked, field.grid.resolution, *_sources(city), start)
    np.testing.assert_array_equal(field(start), fresh(start))
    np.testing.assert_array_equal(field.closed, fresh.closed)
    assert not field.reaches(np.empty(0, dtype=np.int64))  # nothing to reach, nothing expanded
    np.testing.assert_array_equal(field.closed, fresh.closed)



@pytest.mark.parametrize("difficulty", ["medium", "hard"])
def test_a_lookup_stops_once_no_open_corner_can_lower_its_cost(difficulty):
    """A point's lookup expands the field only until none of its corners left open can beat
    the best closed one: along random flights from the start, straying far at times, the costs
    of a fresh field are those of the completed field bit for bit, and some lookups leave a
    free corner open (closing every corner would not)."""
    rng = np.random.default_rng(21)
    left_open = 0
    for _ in range(4):
        city = generate_city(difficulty, seed=rng)
        grid, start = OccupancyGrid.from_city(city, 2.0, 0.5), np.array(city.start.position)
        lazy = _on_demand(grid.blocked, grid.resolution, *_sources(city), start)
        full = _on_demand(grid.blocked, grid.resolution, *_sources(city), start)
        full.g  # noqa: B018 (completes the search)
        point = np.array(city.start.position, dtype=np.float64)
        for step in range(60):
            jump = 12.0 if step % 15 == 14 else 2.0
            point = np.clip(point + rng.normal(0.0, jump, 3), 0.0, np.array(city.size))
            np.testing.assert_array_equal(lazy(point), full(point))
            left_open += _open_corners(lazy, point)
        lazy.close_around(point)  # (what a city worker does at a start, with time to spare)
        assert _open_corners(lazy, point) == 0
        np.testing.assert_array_equal(lazy(point), full(point))
    assert left_open > 0


def _corner_indices(point, res, shape):
    """The reference for a point's corners: the (i, j, k) of the 8 voxel centres around it,
    clipped into a grid of ``shape``."""
    base = np.floor(np.asarray(point) / res - 0.5).astype(int)
    for corner in itertools.product((0, 1), repeat=3):
        yield tuple(np.clip(base + corner, 0, np.array(shape) - 1))


def _open_corners(field, point):
    """How many free corners of ``point`` the field has not closed yet."""
    shape = field.grid.shape
    return sum(not field.grid.blocked[idx] and not field.closed[np.ravel_multi_index(idx, shape)]
               for idx in _corner_indices(point, field.grid.resolution, shape))


def test_generated_cities_and_routes_are_the_ones_the_a_star_check_drew(monkeypatch):
    """New layouts (``RandomCity-v0``) and a fixed city's random routes (labelled once) draw
    what the A* check drew before."""
    from uavdqn.envs.config import EnvConfig
    from uavdqn.envs.task import CityTask
    from uavdqn.world import generator
    from uavdqn.world.generator import place_route

    task = CityTask(1, EnvConfig.from_kwargs(city="paper", route="random"))
    paper, spec = task.base_city, task._route_spec

    def draw():
        rng = np.random.default_rng(4)
        cities = [generate_city("mixed", seed=rng).to_dict() for _ in range(8)]
        routes = [place_route(paper, spec, rng, many=True) for _ in range(8)]
        return cities, [(r.start, r.destination) for r in routes]

    new = draw()
    monkeypatch.setattr(generator, "route_reachable",
                        lambda c, r, res, label=True: shortest_path(c, r, res).reachable)
    assert draw() == new


def test_occupancy_is_conservative_for_the_uav_radius(tiny):
    grid = OccupancyGrid.from_city(tiny, resolution=1.0, inflate=0.5)
    free = np.argwhere(~grid.blocked)
    ptype, params, _, _ = city_primitives(tiny)
    d = distances_to_obstacles(ptype, params, grid.centre(free))
    assert d.min() >= 0.5 + math.sqrt(3) / 2 - 1e-9
    assert grid.blocked.mean() < 0.9


@pytest.mark.parametrize("name", ["paper", "hard", "walls", "downtown", "polygons"])
def test_occupancy_blocks_exactly_the_voxels_within_the_margin(name):
    """Against every voxel centre's distance to the nearest primitive: a voxel is blocked
    exactly when that distance, or its distance to the map's bounds, is under the margin
    (the kernel skips most of a box's evaluations; it must block the same voxels)."""
    city = (City.preset(name) if name == "paper" else polygon_city() if name == "polygons"
            else generate_city(name, seed=11))
    for res, inflate in ((2.0, 0.5), (1.5, 0.0)):
        grid = OccupancyGrid.from_city(city, resolution=res, inflate=inflate)
        margin = inflate + res * math.sqrt(3.0) / 2.0
        cells = np.argwhere(np.ones(grid.blocked.shape, bool))
        centre = grid.centre(cells)
        ptype, params, _, _ = city_primitives(city)
        near = distances_to_obstacles(ptype, params, centre) < margin
        edge = ((centre < margin) | (centre > np.array(city.size) - margin)).any(axis=1)
        np.testing.assert_array_equal(grid.blocked[tuple(cells.T)], near | edge)


def test_occupancy_of_polygon_footprints_against_point_in_polygon(rng):
    """Every voxel centre inside a footprint (even-odd rule) is blocked; sampled free voxels
    clear the sampled surfaces by the inflation."""
    city = polygon_city()
    grid = OccupancyGrid.from_city(city, resolution=1.0, inflate=0.5)
    cells = np.argwhere(np.ones(grid.blocked.shape, bool))
    centre = grid.centre(cells)
    inside = np.zeros(len(cells), bool)
    for b in city.buildings:
        inside |= inside_polygon(centre[:, 0], centre[:, 1], b.corners) & (centre[:, 2] <= b.height)
    assert inside.sum() > 1000 and grid.blocked[tuple(cells[inside].T)].all()
    free = centre[~grid.blocked[tuple(cells.T)]]
    surface = sample_surface(city, spacing=0.1)
    for p in free[rng.choice(len(free), 200, replace=False)]:
        assert np.sqrt(((surface - p) ** 2).sum(axis=1)).min() >= 0.5 - 0.1


@pytest.mark.parametrize("name", ["tiny", "paper", "hard", "polygons"])
def test_shortest_path_is_flyable_and_no_shorter_than_the_straight_line(name):
    city = (generate_city("hard", seed=8) if name == "hard"
            else polygon_city() if name == "polygons" else City.preset(name))
    path = shortest_path(city, uav_radius=0.5)
    assert path.reachable
    wp = path.waypoints
    np.testing.assert_allclose(wp[0], city.start.position)
    np.testing.assert_allclose(wp[-1], city.destination.position)
    frac, _, _ = sweep(SceneBatch.from_city(city), wp[:-1], wp[1:], 0.5)
    assert (frac == 1.0).all(), "a path segment collides"
    assert city.start_to_destination < path.length <= path.grid_length + 1e-9


def test_walled_in_destination_is_unreachable():
    walls = [{"center": [30.0, 24.0], "size": [12.0, 1.0], "height": 19.0},
             {"center": [30.0, 36.0], "size": [12.0, 1.0], "height": 19.0},
             {"center": [24.0, 30.0], "size": [1.0, 11.0], "height": 19.0},
             {"center": [36.0, 30.0], "size": [1.0, 11.0], "height": 19.0}]
    city = City.from_dict({"format": "uavdqn.city/1", "name": "box", "size": [40.0, 40.0, 20.0],
                           "buildings": walls, "trees": [],
                           "start": {"position": [5.0, 5.0, 5.0]},
                           "destination": {"position": [30.0, 30.0, 5.0], "radius": 1.0}})
    path = shortest_path(city)
    assert not path.reachable and path.length == math.inf


def test_cost_to_go_decreases_towards_the_destination(tiny):
    field = cost_to_go(tiny)
    path = shortest_path(tiny)
    values = field(path.waypoints)
    assert values[-1] < values[0]
    assert field(np.array([tiny.start.position]))[0] == pytest.approx(path.length, rel=0.25)


def test_cost_to_go_lookup_is_the_best_corner_against_a_brute_force_reference(rng):
    city = generate_city("medium", seed=4)
    field = cost_to_go(city)
    res = field.grid.resolution
    points = rng.uniform(-3.0, np.add(city.size, 3.0), (500, 3))  # some outside the grid
    expected = []
    for p in points:  # every corner of the voxel-centre cell around p, clipped into the grid
        best = math.inf
        for idx in _corner_indices(p, res, field.g.shape):
            centre = (np.array(idx) + 0.5) * res
            best = min(best, field.g[idx] + math.dist(centre, p))
        expected.append(best)
    np.testing.assert_allclose(field(points), expected, rtol=0, atol=1e-9)
    assert np.isfinite(field(points)).mean() > 0.5  # most of the city is reachable


def test_routes_of_one_city_share_its_compiled_obstacles():
    city = generate_city("medium", seed=2)
    other = city.with_route(Pose(position=city.destination.position),
                            Destination(position=city.start.position))
    a, b = SceneBatch.from_city(city), SceneBatch.from_city(other)
    assert a.cell_items is b.cell_items and a.params is b.params
    assert OccupancyGrid.from_city(city) is OccupancyGrid.from_city(other)
    np.testing.assert_array_equal(b.dest[0, :3], city.start.position)
    np.testing.assert_array_equal(a.dest[0, :3], city.destination.position)
    assert cost_to_go(city) is not cost_to_go(other)  # a field is the route's own
    assert cost_to_go(other)(np.array(city.start.position))[0] < 3.0
