"""Shortest-path planning through a city: A* and Dijkstra on the inflated occupancy grid.

:func:`shortest_path` is the baseline every learned policy is measured against: A* over the
26-connected free voxels of an :class:`~uavdqn.world.occupancy.OccupancyGrid` (Euclidean
heuristic, so optimal on the grid), then string-pulled with the exact continuous sweep of
:mod:`uavdqn.world.sweep` so the reported length is close to the true any-angle shortest path.

:func:`cost_to_go` is the grid's Dijkstra distance to the destination, expanded on demand
(:class:`CostToGo`); the autopilot uses it to pick, at each step, the action that gets
closest to the destination along free space, and ``progress: path`` rewards follow it.

Example:
    >>> from uavdqn import City
    >>> from uavdqn.world import shortest_path
    >>> path = shortest_path(City.preset("tiny"))
    >>> path.reachable, path.length > City.preset("tiny").start_to_destination
    (True, True)
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numba as nb
import numpy as np

from uavdqn.world.city import City
from uavdqn.world.occupancy import OccupancyGrid
from uavdqn.world.scene import SceneBatch
from uavdqn.world.sweep import DEFAULT_MIN_STEP, sweep, sweep_spheres

_OFFSETS = np.array(
    [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)
     if (a, b, c) != (0, 0, 0)],
    dtype=np.int64,
)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _heap_push(keys, vals, size, key, val):
    if size == keys.shape[0]:
        nk = np.empty(keys.shape[0] * 2)
        nv = np.empty(keys.shape[0] * 2, dtype=np.int64)
        nk[:size] = keys[:size]
        nv[:size] = vals[:size]
        keys = nk
        vals = nv
    i = size
    keys[i] = key
    vals[i] = val
    while i > 0:
        parent = (i - 1) // 2
        if keys[parent] <= keys[i]:
            break
        keys[parent], keys[i] = keys[i], keys[parent]
        vals[parent], vals[i] = vals[i], vals[parent]
        i = parent
    return keys, vals, size + 1


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _heap_pop(keys, vals, size):
    key = keys[0]
    val = vals[0]
    size -= 1
    keys[0] = keys[size]
    vals[0] = vals[size]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= size:
            break
        child = left
        if left + 1 < size and keys[left + 1] < keys[left]:
            child = left + 1
        if keys[i] <= keys[child]:
            break
        keys[child], keys[i] = keys[i], keys[child]
        vals[child], vals[i] = vals[i], vals[child]
        i = child
    return key, val, size


@nb.njit(cache=True, nogil=True)
def _move_costs(res, offsets):
    """The cost of each neighbour move: ``res`` times its length in voxels."""
    step = np.empty(offsets.shape[0])
    for o in range(offsets.shape[0]):
        step[o] = res * math.sqrt(offsets[o, 0] ** 2 + offsets[o, 1] ** 2 + offsets[o, 2] ** 2)
    return step


@nb.njit(cache=True, nogil=True, error_model="numpy")
def grid_search(blocked, res, sources, source_cost, target, offsets):
    """A* (``target >= 0``, Euclidean heuristic) or Dijkstra (``target = -1``) on the grid.

    Args:
        blocked: (nx, ny, nz) bool; blocked voxels are never entered.
        res: voxel size, the cost of an axis move.
        sources: flat indices of start voxels; source_cost: their initial costs.
        target: flat index of the goal voxel, or -1 to expand everything (cost-to-go field).
        offsets: (26, 3) neighbour offsets.

    Returns:
        (g, parent): cost from the sources to every voxel reached (inf elsewhere) and the
        predecessor of each voxel on its cheapest path (-1 for sources and unreached).
    """
    nx, ny, nz = blocked.shape
    total = nx * ny * nz
    flat = blocked.ravel()
    g = np.full(total, np.inf)
    parent = np.full(total, -1, dtype=np.int64)
    closed = np.zeros(total, dtype=np.bool_)
    keys = np.empty(1024)
    vals = np.empty(1024, dtype=np.int64)
    size = 0
    tx = ty = tz = 0
    if target >= 0:
        tx = target // (ny * nz)
        ty = (target // nz) % ny
        tz = target % nz
    step = _move_costs(res, offsets)
    for s in range(sources.shape[0]):
        node = sources[s]
        if flat[node] or source_cost[s] >= g[node]:
            continue
        g[node] = source_cost[s]
        h = 0.0
        if target >= 0:
            sx = node // (ny * nz)
            sy = (node // nz) % ny
            sz = node % nz
            h = res * math.sqrt((sx - tx) ** 2 + (sy - ty) ** 2 + (sz - tz) ** 2)
        keys, vals, size = _heap_push(keys, vals, size, g[node] + h, node)
    while size > 0:
        _, node, size = _heap_pop(keys, vals, size)
        if closed[node]:
            continue
        closed[node] = True
        if node == target:
            break
        ix = node // (ny * nz)
        iy = (node // nz) % ny
        iz = node % nz
        for o in range(offsets.shape[0]):
            ax = ix + offsets[o, 0]
            ay = iy + offsets[o, 1]
            az = iz + offsets[o, 2]
            if ax < 0 or ay < 0 or az < 0 or ax >= nx or ay >= ny or az >= nz:
                continue
            nb_ = (ax * ny + ay) * nz + az
            if flat[nb_] or closed[nb_]:
                continue
            ng = g[node] + step[o]
            if ng < g[nb_]:
                g[nb_] = ng
                parent[nb_] = node
                h = 0.0
                if target >= 0:
                    h = res * math.sqrt((ax - tx) ** 2 + (ay - ty) ** 2 + (az - tz) ** 2)
                keys, vals, size = _heap_push(keys, vals, size, ng + h, nb_)
    return g, parent


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _aim_distance(node, ny, nz, res, aim):
    """A* heuristic of the on-demand field: the length of the shortest move chain from voxel
    ``node`` to the voxel ``aim`` (its three indices) on an empty grid (the octile distance in
    3D), shrunk by one part in 10**9 so that rounding never makes it inconsistent."""
    dx = abs(node // (ny * nz) - aim[0])
    dy = abs((node // nz) % ny - aim[1])
    dz = abs(node % nz - aim[2])
    hi = max(dx, dy, dz)
    lo = min(dx, dy, dz)
    mid = dx + dy + dz - hi - lo
    return (1.0 - 1e-9) * res * (math.sqrt(3.0) * lo + math.sqrt(2.0) * (mid - lo) + (hi - mid))


# The on-demand field's open set is a 4-ary heap with each voxel's place in ``pos`` (its index
# plus one; 0: never reached, -1: closed), so a cheaper cost moves the voxel up instead of
# pushing a duplicate. A voxel's cost in ``g`` means something once it is reached: both arrays
# start as untouched memory (zeros and nothing), so a field costs the pages its search touches,
# not a pass over the whole grid (a city carries one, and an env holds one city per UAV).
_UNSEEN, _CLOSED = 0, -1


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _sift_up(keys, nodes, pos, i):
    key, node = keys[i], nodes[i]
    while i > 0:
        parent = (i - 1) >> 2
        if keys[parent] <= key:
            break
        keys[i], nodes[i] = keys[parent], nodes[parent]
        pos[nodes[i]] = i + 1
        i = parent
    keys[i], nodes[i] = key, node
    pos[node] = i + 1


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _sift_down(keys, nodes, pos, size, i):
    key, node = keys[i], nodes[i]
    while True:
        first = 4 * i + 1
        if first >= size:
            break
        best, best_key = first, keys[first]
        for c in range(first + 1, min(first + 4, size)):
            if keys[c] < best_key:
                best, best_key = c, keys[c]
        if key <= best_key:
            break
        keys[i], nodes[i] = best_key, nodes[best]
        pos[nodes[i]] = i + 1
        i = best
    keys[i], nodes[i] = key, node
    pos[node] = i + 1


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _offer(keys, nodes, pos, size, node, key):
    """Put ``node`` in the open set at ``key`` (room for it is the caller's), or lower its key
    there; returns the heap's size."""
    if pos[node] > 0:
        keys[pos[node] - 1] = key
        _sift_up(keys, nodes, pos, pos[node] - 1)
        return size
    keys[size], nodes[size] = key, node
    _sift_up(keys, nodes, pos, size)
    return size + 1


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _room(keys, nodes, size, more):
    """The heap's arrays, grown (doubled) to hold ``more`` entries beyond ``size``."""
    cap = max(2 * keys.shape[0], size + more)
    grown_keys = np.empty(cap)
    grown_nodes = np.empty(cap, dtype=nodes.dtype)
    grown_keys[:size] = keys[:size]
    grown_nodes[:size] = nodes[:size]
    return grown_keys, grown_nodes


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _field_open(blocked, res, sources, source_cost, aim):
    """The on-demand field before any expansion: (g, pos, heap keys, heap voxels, size)."""
    nx, ny, nz = blocked.shape
    total = nx * ny * nz
    flat = blocked.ravel()
    g = np.empty(total)
    pos = np.zeros(total, dtype=np.int32)
    keys = np.empty(max(1024, sources.shape[0]))
    nodes = np.empty(keys.shape[0], dtype=np.int32)
    size = 0
    for s in range(sources.shape[0]):
        node = sources[s]
        if flat[node] or (pos[node] != _UNSEEN and source_cost[s] >= g[node]):
            continue
        g[node] = source_cost[s]
        size = _offer(keys, nodes, pos, size, node,
                      g[node] + _aim_distance(node, ny, nz, res, aim))
    return g, pos, keys, nodes, size


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _field_expand(blocked, res, g, pos, keys, nodes, size, aim, offsets, want, budget=-1,
                  stop=math.inf):
    """Resume the on-demand field's A*: expand until any voxel of ``want`` (flat ids) is
    closed (none: until nothing is left open), until ``budget`` voxels are closed when it
    is not negative, or until every open key exceeds ``stop``. Returns the heap (keys,
    voxels, size); ``g`` and ``pos`` are updated in place."""
    nx, ny, nz = blocked.shape
    flat = blocked.ravel()
    step = _move_costs(res, offsets)
    done = False
    low, high = flat.shape[0], -1  # the wanted ids' span: most closed voxels fall outside it
    for w in want:
        done = done or pos[w] == _CLOSED
        low, high = min(low, w), max(high, w)
    while size > 0 and budget != 0 and not done and keys[0] <= stop:
        budget -= 1
        node = nodes[0]
        size -= 1
        if size > 0:
            keys[0], nodes[0] = keys[size], nodes[size]
            _sift_down(keys, nodes, pos, size, 0)
        pos[node] = _CLOSED
        if low <= node <= high:
            for w in want:
                done = done or w == node
        if size + offsets.shape[0] > keys.shape[0]:
            keys, nodes = _room(keys, nodes, size, offsets.shape[0])
        ix = node // (ny * nz)
        iy = (node // nz) % ny
        iz = node % nz
        for o in range(offsets.shape[0]):
            ax = ix + offsets[o, 0]
            ay = iy + offsets[o, 1]
            az = iz + offsets[o, 2]
            if ax < 0 or ay < 0 or az < 0 or ax >= nx or ay >= ny or az >= nz:
                continue
            nb_ = (ax * ny + ay) * nz + az
            if flat[nb_] or pos[nb_] == _CLOSED:
                continue
            ng = g[node] + step[o]
            if pos[nb_] == _UNSEEN or ng < g[nb_]:
                g[nb_] = ng
                size = _offer(keys, nodes, pos, size, nb_,
                              ng + _aim_distance(nb_, ny, nz, res, aim))
    return keys, nodes, size


@nb.njit(cache=True, nogil=True)
def _root(parent, v):
    """The representative of run v's set (:func:`free_components`), halving the path on the way."""
    while parent[v] != v:
        parent[v] = parent[parent[v]]
        v = parent[v]
    return v


@nb.njit(cache=True, nogil=True)
def free_components(blocked):
    """Label the connected components of the free voxels under the 26-neighbour moves.

    Two free voxels are in one component when a chain of moves to any of the 26 neighbours
    through free voxels joins them: exactly when :func:`grid_search` finds a path between them.
    Each column's free voxels come in runs along z, joined within; two runs of neighbouring
    columns are joined when their heights overlap or touch (union-find over the runs, each
    column against the four neighbour columns before it in flat order).

    Returns:
        labels: (nx * ny * nz,) int64, the same label for voxels of one component (the
        smallest flat index in it), -1 for blocked voxels.
    """
    nx, ny, nz = blocked.shape
    flat = blocked.ravel()
    columns = nx * ny
    most = columns * ((nz + 1) // 2)  # a run and a blocked voxel take at least two voxels
    low = np.empty(most, dtype=np.int64)
    high = np.empty(most, dtype=np.int64)
    column = np.empty(most, dtype=np.int64)
    first = np.empty(columns + 1, dtype=np.int64)  # column c's runs: first[c] .. first[c + 1]
    runs = 0
    for c in range(columns):
        first[c] = runs
        z = 0
        while z < nz:
            if flat[c * nz + z]:
                z += 1
                continue
            low[runs] = z
            while z < nz and not flat[c * nz + z]:
                z += 1
            high[runs] = z - 1
            column[runs] = c
            runs += 1
    first[columns] = runs
    parent = np.arange(runs)  # runs are numbered in flat order: a root is its set's first run
    for ix in range(nx):
        for iy in range(ny):
            c = ix * ny + iy
            for dx, dy in ((-1, -1), (-1, 0), (-1, 1), (0, -1)):
                ax, ay = ix + dx, iy + dy
                if ax < 0 or ay < 0 or ay >= ny:
                    continue
                d = ax * ny + ay
                a, b = first[c], first[d]
                while a < first[c + 1] and b < first[d + 1]:
                    if high[b] < low[a] - 1:
                        b += 1
                    elif high[a] < low[b] - 1:
                        a += 1
                    else:
                        ra, rb = _root(parent, a), _root(parent, b)
                        if ra < rb:
                            parent[rb] = ra
                        elif rb < ra:
                            parent[ra] = rb
                        if high[a] < high[b]:
                            a += 1
                        else:
                            b += 1
    labels = np.full(columns * nz, -1, dtype=np.int64)
    for r in range(runs):
        root = _root(parent, r)
        name = column[root] * nz + low[root]
        for z in range(low[r], high[r] + 1):
            labels[column[r] * nz + z] = name
    return labels


@dataclass(frozen=True)
class PlannedPath:
    """Result of :func:`shortest_path`.

    Attributes:
        reachable: whether the destination can be reached at all.
        waypoints: (M, 3) positions from the start to the destination centre (empty if not).
        length: total length in metres (inf if unreachable).
        grid_length: length of the raw voxel path before string pulling.
    """

    reachable: bool
    waypoints: np.ndarray
    length: float
    grid_length: float


def _connect(grid: OccupancyGrid, scene: SceneBatch, point: np.ndarray, radius: float,
             max_rings: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Free voxels near ``point`` that a straight sweep reaches from it: (flat ids, costs).

    The ring of voxels around the point's own voxel (its cube of side 3, then 5, ...) whose
    centres the UAV reaches in a straight line, in flat order, the first ring that has any; the
    costs are the distances to those centres."""
    point = np.asarray(point, dtype=np.float64)
    flat, centres = _connect_ring(grid.blocked, grid.resolution, point, float(radius),
                                  max_rings, scene.ptype, scene.params, scene.kind, scene.aabb,
                                  scene.prim_start, scene.bounds, DEFAULT_MIN_STEP)
    return flat, np.linalg.norm(centres - point, axis=1)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _connect_ring(blocked, res, point, radius, max_rings, ptype, params, kind, aabb,
                  prim_start, bounds, min_step):
    """:func:`_connect`'s search: (flat ids, centres) of the first ring's reachable voxels."""
    nx, ny, nz = blocked.shape
    shape = (nx, ny, nz)
    centre = np.empty(3, dtype=np.int64)
    for a in range(3):
        centre[a] = min(max(math.floor(point[a] / res), 0), shape[a] - 1)
    box = (2 * max_rings + 1) ** 3
    idx = np.empty((box, 3), dtype=np.int64)
    p0 = np.empty((box, 3))
    for m in range(box):
        p0[m] = point
    scene_of = np.zeros(box, dtype=np.int64)
    for ring in range(1, max_rings + 1):
        m = 0
        for i in range(max(centre[0] - ring, 0), min(centre[0] + ring, nx - 1) + 1):
            for j in range(max(centre[1] - ring, 0), min(centre[1] + ring, ny - 1) + 1):
                for k in range(max(centre[2] - ring, 0), min(centre[2] + ring, nz - 1) + 1):
                    if not blocked[i, j, k]:
                        idx[m, 0], idx[m, 1], idx[m, 2] = i, j, k
                        m += 1
        if m == 0:
            continue
        centres = (idx[:m].astype(np.float64) + 0.5) * res
        frac, _, _ = sweep_spheres(p0[:m], centres, radius, scene_of[:m], ptype, params, kind,
                                   aabb, prim_start, bounds, min_step)
        ok = np.flatnonzero(frac >= 1.0)
        if ok.shape[0] > 0:
            flat = np.empty(ok.shape[0], dtype=np.int64)
            for q in range(ok.shape[0]):
                flat[q] = (idx[ok[q], 0] * ny + idx[ok[q], 1]) * nz + idx[ok[q], 2]
            return flat, centres[ok]
    return np.zeros(0, dtype=np.int64), np.zeros((0, 3))


def _string_pull(scene: SceneBatch, pts: np.ndarray, radius: float) -> np.ndarray:
    """Greedy shortcutting: from each kept waypoint jump to the farthest one in clear sight."""
    out = [pts[0]]
    i = 0
    while i < len(pts) - 1:
        rest = pts[i + 1:]
        frac, _, _ = sweep(scene, np.repeat(pts[i][None], len(rest), 0), rest, radius)
        clear = np.nonzero(frac >= 1.0)[0]
        j = i + 1 + (int(clear[-1]) if len(clear) else 0)
        out.append(pts[j])
        i = j
    return np.asarray(out)


def _path_length(pts: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()) if len(pts) > 1 else 0.0


def shortest_path(city: City, uav_radius: float = 0.5, resolution: float = 2.0,
                  start=None, goal=None) -> PlannedPath:
    """Shortest collision-free path for a UAV of ``uav_radius`` from the start to the goal.

    Args:
        city: the city.
        uav_radius: UAV sphere radius in metres; the grid is inflated by it.
        resolution: voxel size in metres (smaller is tighter and slower).
        start, goal: (x, y, z); default the city's start and destination centre.

    Returns:
        A :class:`PlannedPath`; ``reachable`` is False when no path exists on the grid.
    """
    start = np.asarray(city.start.position if start is None else start, dtype=np.float64)
    goal = np.asarray(city.destination.position if goal is None else goal, dtype=np.float64)
    ends = _search_ends(city, start, goal, uav_radius, resolution)
    if ends is None:
        length = float(np.linalg.norm(goal - start))
        return PlannedPath(True, np.stack([start, goal]), length, length)
    grid, src, src_cost, target = ends
    unreachable = PlannedPath(False, np.zeros((0, 3)), math.inf, math.inf)
    if target < 0:
        return unreachable
    g, parent = grid_search(grid.blocked, grid.resolution, src, src_cost, target, _OFFSETS)
    if not math.isfinite(g[target]):
        return unreachable
    chain = [target]
    while parent[chain[-1]] >= 0:
        chain.append(int(parent[chain[-1]]))
    chain.reverse()
    ny, nz = grid.shape[1], grid.shape[2]
    flat = np.asarray(chain)
    idx = np.stack([flat // (ny * nz), (flat // nz) % ny, flat % nz], axis=1)
    pts = np.concatenate([start[None], grid.centre(idx), goal[None]])
    grid_length = _path_length(pts)
    pulled = _string_pull(SceneBatch.from_city(city), pts, uav_radius)
    return PlannedPath(True, pulled, _path_length(pulled), grid_length)


def _search_ends(city: City, start: np.ndarray, goal: np.ndarray, uav_radius: float,
                 resolution: float,
                 goal_voxels: Callable[[], tuple[np.ndarray, np.ndarray]] | None = None
                 ) -> tuple[OccupancyGrid, np.ndarray, np.ndarray, int] | None:
    """What the grid search runs between: None when the straight line from ``start`` to
    ``goal`` is clear; else (the grid, the start's voxels and their costs, the goal's cheapest
    voxel, which A* needs as its one target), the target -1 when either end reaches no free
    voxel. ``goal_voxels`` returns the goal's voxels where they are kept."""
    scene = SceneBatch.from_city(city)
    direct, _, _ = sweep(scene, start, goal, uav_radius)
    if direct[0] >= 1.0:
        return None
    grid = OccupancyGrid.from_city(city, resolution, uav_radius)
    src, src_cost = _connect(grid, scene, start, uav_radius)
    dst, dst_cost = goal_voxels() if goal_voxels else _connect(grid, scene, goal, uav_radius)
    if len(src) == 0 or len(dst) == 0:
        return grid, src, src_cost, -1
    return grid, src, src_cost, int(dst[np.argmin(dst_cost)])


def _destination_voxels(city: City, uav_radius: float, resolution: float
                        ) -> tuple[np.ndarray, np.ndarray]:
    """The free voxels the city's destination reaches by a straight sweep, and their costs
    (kept with the route: the route check and the cost-to-go field both start from them)."""
    def build() -> tuple[np.ndarray, np.ndarray]:
        grid = OccupancyGrid.from_city(city, resolution, uav_radius)
        goal = np.asarray(city.destination.position, dtype=np.float64)
        return _connect(grid, SceneBatch.from_city(city), goal, uav_radius)
    return city.derived(("destination_voxels", uav_radius, resolution), build)


def _one_cluster(voxels: np.ndarray, shape: tuple[int, int, int]) -> bool:
    """Whether the voxels (flat ids) form one chain of grid neighbours among themselves, so
    that one component of the free space holds them all."""
    idx = np.stack(np.unravel_index(voxels, shape), axis=1)
    near = np.abs(idx[:, None, :] - idx[None, :, :]).max(axis=2) <= 1
    seen = np.zeros(len(voxels), dtype=bool)
    seen[0] = True
    while True:
        grown = near[seen].any(axis=0)
        if (grown == seen).all():
            return bool(seen.all())
        seen = grown


def route_reachable(city: City, uav_radius: float = 0.5, resolution: float = 2.0, *,
                    label: bool = True) -> bool:
    """Whether :func:`shortest_path` finds a path from the city's start to its destination.

    The same answer, looked up in the free voxels' components: labelled once per layout, they
    are shared by every route drawn in it. Labelling a grid costs about one search, so for a
    layout that draws a single route ``label=False`` searches instead, unless the components
    are already there: the route's cost-to-go field (:func:`cost_to_go`) is expanded until it
    closes a voxel of the start (the first it reaches), or is exhausted. A* would search from
    the start for the destination's cheapest voxel; when the destination's voxels are
    neighbours of one another they lie in one component and the two answers agree, so the
    field, which the env's path progress reads anyway, is searched once for both. Otherwise
    A* answers.
    """
    def destination() -> tuple[np.ndarray, np.ndarray]:
        return _destination_voxels(city, uav_radius, resolution)
    ends = _search_ends(city, np.asarray(city.start.position, dtype=np.float64),
                        np.asarray(city.destination.position, dtype=np.float64), uav_radius,
                        resolution, goal_voxels=destination)
    if ends is None:
        return True
    grid, src, src_cost, target = ends
    if target < 0:
        return False
    key = ("components", resolution, uav_radius)
    if not label and not city.has_derived(key, route=False):
        if _one_cluster(destination()[0], grid.shape):
            return cost_to_go(city, uav_radius, resolution).reaches(src)
        aim = grid.centre(np.array(np.unravel_index(target, grid.shape)))
        return math.isfinite(CostToGo(grid, src, src_cost, aim).settle(target))
    labels = city.derived(key, lambda: free_components(grid.blocked), route=False)
    return bool(np.any(labels[src] == labels[target]))


class CostToGo:
    """Dijkstra distance from every free voxel to the destination (inf where unreachable),
    computed on demand.

    The search runs from the destination's voxels as A* aimed at ``aim`` (the route's start)
    and stops as soon as the voxels a lookup needs are closed; the next lookup resumes it,
    aimed at its own point when it strays far from what is closed (:func:`_field_lookup`).
    With a consistent heuristic a closed voxel's cost is final, and it is the cost Dijkstra
    over the whole grid gives, bit for bit (``tests/test_planner.py``), so an episode near its
    route expands a small part of the grid (``benchmarks/planner.py``). A lock guards the
    search: the slots of a fixed city share its field, and their resets run in threads.
    """

    def __init__(self, grid: OccupancyGrid, sources: np.ndarray, source_cost: np.ndarray,
                 aim: np.ndarray) -> None:
        self.grid = grid
        # the heuristic aims at the voxel holding ``aim``: its indices, found once
        self._aim = np.floor(np.asarray(aim, dtype=np.float64) / grid.resolution)
        self._lock = threading.Lock()
        self._g, self._pos, self._keys, self._nodes, self._size = _field_open(
            grid.blocked, grid.resolution, np.asarray(sources, dtype=np.int64),
            np.asarray(source_cost, dtype=np.float64), self._aim)

    def __getstate__(self) -> dict:
        # a field travels between processes (``city_workers``) without its lock, and with only
        # the voxels its search has reached: a fresh field has reached a few percent of them.
        state = {k: v for k, v in self.__dict__.items() if k not in ("_lock", "_g", "_pos")}
        reached = np.flatnonzero(self._pos != _UNSEEN)  # on a mask: far faster than on ints
        return {**state, "_reached": (self._g.shape[0], reached, self._g[reached],
                                      self._pos[reached])}

    def __setstate__(self, state: dict) -> None:
        total, reached, g, pos = state.pop("_reached")
        self.__dict__.update(state)
        self._g = np.empty(total)
        self._g[reached] = g
        self._pos = np.zeros(total, dtype=pos.dtype)
        self._pos[reached] = pos
        self._lock = threading.Lock()

    def _expand(self, want: np.ndarray) -> None:
        with self._lock:
            self._keys, self._nodes, self._size = _field_expand(
                self.grid.blocked, self.grid.resolution, self._g, self._pos, self._keys,
                self._nodes, self._size, self._aim, _OFFSETS, want)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """Estimated remaining path length from each point (M, 3): the best over the 8
        surrounding voxel centres of (their cost + the straight distance to them)."""
        points = np.atleast_2d(np.asarray(points, dtype=np.float64))
        with self._lock:
            out, self._keys, self._nodes, self._size = _field_lookup(
                self.grid.blocked, self.grid.resolution, self._g, self._pos, self._keys,
                self._nodes, self._size, self._aim, _OFFSETS, points)
        return out

    def close_around(self, point: np.ndarray, give_up: Callable[[], bool] | None = None
                     ) -> bool:
        """Expand the field until every free corner of ``point`` (3,) is closed: more than a
        lookup there needs (it stops once no open corner can lower the cost), but what later
        lookups nearby may need. ``give_up`` is asked before each corner; returns whether all
        are closed. A city worker does this at a new city's start while no other job waits
        (:mod:`uavdqn.envs.prefetch`)."""
        corners, distances = np.empty(8, dtype=np.int64), np.empty(8)
        _corners(np.asarray(point, dtype=np.float64).ravel(), self.grid.resolution,
                 self.grid.shape, corners, distances)
        for voxel in corners[~self.grid.blocked.ravel()[corners]]:
            if give_up is not None and give_up():
                return False
            self.settle(int(voxel))
        return True

    def reaches(self, voxels: np.ndarray) -> bool:
        """Whether any of the voxels (flat ids) has a finite cost: the search runs until the
        first of them is closed (a closed voxel has a finite cost), or until nothing is left
        open. The first one the search reaches, not a given one: the others may cost it
        much more of the grid."""
        voxels = np.asarray(voxels, dtype=np.int64).ravel()
        if len(voxels) == 0:  # (an empty set would expand the whole field)
            return False
        self._expand(voxels)
        return bool(np.any(self._pos[voxels] == _CLOSED))

    def settle(self, voxel: int) -> float:
        """The final cost of one voxel (flat index): the search runs until it is closed."""
        self._expand(np.array([voxel], dtype=np.int64))
        return float(self._g[voxel]) if self._pos[voxel] != _UNSEEN else math.inf

    @property
    def g(self) -> np.ndarray:
        """The whole field, (nx, ny, nz) (the search is completed first)."""
        self._expand(np.empty(0, dtype=np.int64))
        return np.where(self._pos == _UNSEEN, np.inf, self._g).reshape(self.grid.shape)

    @property
    def closed(self) -> np.ndarray:
        """Which voxels (flat) have their final cost so far (all of them once nothing is
        left open: the rest are unreachable)."""
        return (self._pos == _CLOSED) | (self._size == 0)

    @property
    def expanded(self) -> float:
        """The fraction of the grid's voxels expanded so far."""
        return float((self._pos == _CLOSED).mean())


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _reaim(g, pos, keys, nodes, size, ny, nz, res, aim, target):
    """Aim the open set's A* at voxel indices ``target`` instead of ``aim`` (updated in place):
    every open voxel's key becomes its cost plus the new heuristic, and the heap is rebuilt.

    A closed voxel's cost stays final under any consistent heuristic: the open set still
    separates the closed voxels from the rest, which is all that A*'s proof needs."""
    if aim[0] == target[0] and aim[1] == target[1] and aim[2] == target[2]:
        return
    aim[:] = target
    for j in range(size):
        keys[j] = g[nodes[j]] + _aim_distance(nodes[j], ny, nz, res, aim)
    for j in range((size - 2) // 4, -1, -1):
        _sift_down(keys, nodes, pos, size, j)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _corners(point, res, shape, corner, dist):
    """A point's 8 corners, the voxel centres around it, clipped into a grid of ``shape``:
    their flat ids into ``corner`` and their distances from the point into ``dist``."""
    nx, ny, nz = shape
    bx = math.floor(point[0] / res - 0.5)
    by = math.floor(point[1] / res - 0.5)
    bz = math.floor(point[2] / res - 0.5)
    k = 0
    for cx in range(2):
        ix = min(max(bx + cx, 0), nx - 1)
        dx = (ix + 0.5) * res - point[0]
        for cy in range(2):
            iy = min(max(by + cy, 0), ny - 1)
            dy = (iy + 0.5) * res - point[1]
            for cz in range(2):
                iz = min(max(bz + cz, 0), nz - 1)
                dz = (iz + 0.5) * res - point[2]
                corner[k] = (ix * ny + iy) * nz + iz
                dist[k] = math.sqrt(dx * dx + dy * dy + dz * dz)
                k += 1


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _field_lookup(blocked, res, g, pos, keys, nodes, size, aim, offsets, points):
    """:meth:`CostToGo.__call__` for (M, 3) points (corners clipped into the grid). Returns
    (costs, heap keys, voxels, size).

    A point's cost is the best over its free corners of (cost + distance), so the field is
    expanded only until no corner left open can beat the best so far: with the heap's least
    key K, an open corner's final cost is at least K minus its heuristic (A*'s invariant), so
    once that bound plus its distance exceeds the best (with a margin far above rounding) the
    corner cannot lower the answer, which is the one closing every corner gives, bit for bit.

    A point whose corners the search, aimed where it is, does not settle within a budget of
    expansions (an eighth of the open set: about what rebuilding the heap costs) is far from
    where the search went so far, a UAV that strayed from its route: the search is aimed at
    the point's own voxel (:func:`_reaim`) and resumed, so that it expands towards the point
    rather than towards the start. The slots of a fixed city share one field, so a lookup near
    what is closed already never pays for the rebuild."""
    _, ny, nz = blocked.shape
    flat = blocked.ravel()
    out = np.full(points.shape[0], np.inf)
    here = np.empty(3)
    corner = np.empty(8, dtype=np.int64)
    dist = np.empty(8)
    want = np.empty(8, dtype=np.int64)
    for m in range(points.shape[0]):
        _corners(points[m], res, blocked.shape, corner, dist)
        budget = max(64, size // 8)
        while True:
            best = np.inf
            for c in range(8):
                if pos[corner[c]] == _CLOSED:
                    best = min(best, g[corner[c]] + dist[c])
            if size == 0:  # nothing left open: the corners not closed are unreachable
                break
            # the corners that may still beat ``best``, and the key beyond which none can
            beat = best + 1e-7 * (1.0 + best)
            wanted, stop = 0, -np.inf
            for c in range(8):
                node = corner[c]
                if flat[node] or pos[node] == _CLOSED:
                    continue
                floor_ = _aim_distance(node, ny, nz, res, aim) - dist[c] + beat
                if keys[0] <= floor_:
                    want[wanted] = node
                    wanted += 1
                    stop = max(stop, floor_)
            if wanted == 0:
                break
            keys, nodes, size = _field_expand(blocked, res, g, pos, keys, nodes, size, aim,
                                              offsets, want[:wanted], budget, stop)
            hit = False
            for w in range(wanted):
                hit = hit or pos[want[w]] == _CLOSED
            if budget > 0 and size > 0 and keys[0] <= stop and not hit:
                # over budget: aim at the point, and search on without one
                for a in range(3):
                    here[a] = min(max(math.floor(points[m, a] / res), 0), blocked.shape[a] - 1)
                _reaim(g, pos, keys, nodes, size, ny, nz, res, aim, here)
                budget = -1
        out[m] = best
    return out, keys, nodes, size


def cost_to_go(city: City, uav_radius: float = 0.5, resolution: float = 2.0) -> CostToGo:
    """The Dijkstra field from the destination over the occupancy grid, computed on demand
    (:class:`CostToGo`) and cached on the city."""
    return city.derived(("cost_to_go", uav_radius, resolution),
                        lambda: _cost_field(city, uav_radius, resolution))


def _cost_field(city: City, uav_radius: float, resolution: float) -> CostToGo:
    grid = OccupancyGrid.from_city(city, resolution, uav_radius)
    dst, dst_cost = _destination_voxels(city, uav_radius, resolution)
    return CostToGo(grid, dst, dst_cost, np.asarray(city.start.position, dtype=np.float64))
