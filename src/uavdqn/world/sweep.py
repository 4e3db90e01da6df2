"""Continuous collision checking of a spherical UAV moving along a straight segment.

This is geometry, so it lives in ``world/`` where the planner and the city generator use it
too; the simulator (``sim/``) calls it every step.

Each step the UAV's centre moves from ``p0`` to ``p1``. We march along the segment by sphere
tracing: at each sample the exact distance to the nearest solid (and to the ground, ceiling and
map boundary) minus the UAV radius is a distance the UAV can certainly move without touching
anything, because distance is 1-Lipschitz. Near a surface the advance is floored at
``min_step`` (1 cm by default), so a step can never tunnel through a thin trunk, a wall or a
corner: the deepest unseen penetration between two samples is ``min_step``. The UAV stops at
the last sample that was clear, at most 1.5 ``min_step`` short of the contact point.

Only primitives whose bounds come within reach of the segment are examined.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from uavdqn.world.geometry import KIND_BUILDING, distance_to_primitive

#: ``collided_with`` codes returned by the kernel (0 means no collision).
HIT_NONE, HIT_BUILDING, HIT_TREE, HIT_GROUND, HIT_CEILING, HIT_BOUNDARY = range(6)
HIT_NAMES = (None, "building", "tree", "ground", "ceiling", "boundary")

#: Default floor on the sphere-tracing advance, in metres.
DEFAULT_MIN_STEP = 0.01


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _clearance(x, y, z, radius, cand, ncand, ptype, params, kind, bx, by, bz):
    """Clearance (distance minus radius) at (x, y, z) and the hit code of the nearest thing."""
    best = z - radius
    code = HIT_GROUND
    c = bz - z - radius
    if c < best:
        best = c
        code = HIT_CEILING
    c = min(min(x, bx - x), min(y, by - y)) - radius
    if c < best:
        best = c
        code = HIT_BOUNDARY
    prim = -1
    for k in range(ncand):
        i = cand[k]
        c = distance_to_primitive(ptype, params, i, x, y, z) - radius
        if c < best:
            best = c
            prim = i
            code = HIT_BUILDING if kind[i] == KIND_BUILDING else HIT_TREE
    if code <= HIT_TREE:
        return best, code, prim
    return best, code, -1


@nb.njit(cache=True, nogil=True, error_model="numpy")
def sweep_spheres(p0, p1, radius, scene_of, ptype, params, kind, aabb, prim_start, bounds,
                  min_step):
    """Sweep N spheres of ``radius`` from ``p0`` (N, 3) to ``p1`` (N, 3).

    Args:
        scene_of: (N,) scene index of each UAV into the scene batch arrays.
        min_step: floor on the marching step in metres.

    Returns:
        (frac, hit, prim): the fraction of the segment travelled before the first contact
        (1.0 when clear), the ``HIT_*`` code, and the primitive index (or -1).
    """
    n = p0.shape[0]
    frac = np.ones(n)
    hit = np.zeros(n, dtype=np.int64)
    prim_hit = np.full(n, -1, dtype=np.int64)
    cand = np.empty(ptype.shape[0], dtype=np.int64)
    for u in range(n):
        s = scene_of[u]
        bx = bounds[s, 0]
        by = bounds[s, 1]
        bz = bounds[s, 2]
        ax = p0[u, 0]
        ay = p0[u, 1]
        az = p0[u, 2]
        vx = p1[u, 0] - ax
        vy = p1[u, 1] - ay
        vz = p1[u, 2] - az
        length = math.sqrt(vx * vx + vy * vy + vz * vz)
        reach = radius + min_step
        lo_x = min(ax, ax + vx) - reach
        hi_x = max(ax, ax + vx) + reach
        lo_y = min(ay, ay + vy) - reach
        hi_y = max(ay, ay + vy) + reach
        lo_z = min(az, az + vz) - reach
        hi_z = max(az, az + vz) + reach
        ncand = 0
        for i in range(prim_start[s], prim_start[s + 1]):
            if (aabb[i, 0] <= hi_x and aabb[i, 3] >= lo_x and aabb[i, 1] <= hi_y
                    and aabb[i, 4] >= lo_y and aabb[i, 2] <= hi_z and aabb[i, 5] >= lo_z):
                cand[ncand] = i
                ncand += 1
        t = 0.0
        t_safe = 0.0
        while True:
            f = t / length if length > 0.0 else 0.0
            c, code, pi = _clearance(ax + f * vx, ay + f * vy, az + f * vz, radius, cand, ncand,
                                     ptype, params, kind, bx, by, bz)
            if c < 0.0:
                frac[u] = t_safe / length if length > 0.0 else 0.0
                hit[u] = code
                prim_hit[u] = pi
                break
            t_safe = t
            if t >= length:
                break
            # Advance by the clearance less a small skin, so a sample never lands exactly on a
            # surface (where rounding would call it a contact); near a surface, by min_step.
            t = min(length, t + max(c - 0.5 * min_step, min_step))
    return frac, hit, prim_hit


@nb.njit(cache=True, nogil=True, error_model="numpy")
def segment_point_distance(p0, p1, q):
    """Distance from each point q[i] (N, 3) to the segment p0[i]-p1[i]."""
    n = p0.shape[0]
    out = np.empty(n)
    for i in range(n):
        vx = p1[i, 0] - p0[i, 0]
        vy = p1[i, 1] - p0[i, 1]
        vz = p1[i, 2] - p0[i, 2]
        wx = q[i, 0] - p0[i, 0]
        wy = q[i, 1] - p0[i, 1]
        wz = q[i, 2] - p0[i, 2]
        L2 = vx * vx + vy * vy + vz * vz
        t = 0.0
        if L2 > 0.0:
            t = min(1.0, max(0.0, (wx * vx + wy * vy + wz * vz) / L2))
        dx = wx - t * vx
        dy = wy - t * vy
        dz = wz - t * vz
        out[i] = math.sqrt(dx * dx + dy * dy + dz * dz)
    return out


def sweep(scene, p0: np.ndarray, p1: np.ndarray, radius: float,
          scene_of: np.ndarray | None = None, min_step: float = DEFAULT_MIN_STEP):
    """Python-friendly wrapper of :func:`sweep_spheres` for a :class:`SceneBatch`.

    Args:
        scene: the compiled scene batch.
        p0, p1: (N, 3) or (3,) segment ends.
        radius: UAV radius in metres.
        scene_of: (N,) scene of each segment (default: scene 0 for all).

    Returns:
        (frac, hit, prim) as in :func:`sweep_spheres`.
    """
    p0 = np.ascontiguousarray(np.atleast_2d(p0), dtype=np.float64)
    p1 = np.ascontiguousarray(np.atleast_2d(p1), dtype=np.float64)
    if scene_of is None:
        scene_of = np.zeros(len(p0), dtype=np.int64)
    return sweep_spheres(p0, p1, float(radius), np.asarray(scene_of, dtype=np.int64),
                         scene.ptype, scene.params, scene.kind, scene.aabb, scene.prim_start,
                         scene.bounds, float(min_step))


@nb.njit(cache=True, nogil=True)
def _polyline_candidates(path, u, reach, s, aabb, prim_start, cum, cand):
    """Fill ``cum`` with polyline u's arc lengths and ``cand`` with the primitives of scene s
    whose bounds come within ``reach`` of the polyline's; returns how many."""
    m = path.shape[1]
    lo_x = hi_x = path[u, 0, 0]
    lo_y = hi_y = path[u, 0, 1]
    lo_z = hi_z = path[u, 0, 2]
    for j in range(1, m):
        lo_x = min(lo_x, path[u, j, 0])
        hi_x = max(hi_x, path[u, j, 0])
        lo_y = min(lo_y, path[u, j, 1])
        hi_y = max(hi_y, path[u, j, 1])
        lo_z = min(lo_z, path[u, j, 2])
        hi_z = max(hi_z, path[u, j, 2])
        dx = path[u, j, 0] - path[u, j - 1, 0]
        dy = path[u, j, 1] - path[u, j - 1, 1]
        dz = path[u, j, 2] - path[u, j - 1, 2]
        cum[j] = cum[j - 1] + math.sqrt(dx * dx + dy * dy + dz * dz)
    ncand = 0
    for i in range(prim_start[s], prim_start[s + 1]):
        if (aabb[i, 0] <= hi_x + reach and aabb[i, 3] >= lo_x - reach
                and aabb[i, 1] <= hi_y + reach and aabb[i, 4] >= lo_y - reach
                and aabb[i, 2] <= hi_z + reach and aabb[i, 5] >= lo_z - reach):
            cand[ncand] = i
            ncand += 1
    return ncand


@nb.njit(cache=True, nogil=True)
def _point_at(path, u, cum, j, t):
    """(j, x, y, z): the point at arc length ``t`` of polyline u, searching from segment j on
    (the march only moves forward)."""
    m = path.shape[1]
    while j < m - 2 and cum[j + 1] < t:
        j += 1
    seg = cum[j + 1] - cum[j]
    f = (t - cum[j]) / seg if seg > 0.0 else 0.0
    return (j, path[u, j, 0] + f * (path[u, j + 1, 0] - path[u, j, 0]),
            path[u, j, 1] + f * (path[u, j + 1, 1] - path[u, j, 1]),
            path[u, j, 2] + f * (path[u, j + 1, 2] - path[u, j, 2]))


@nb.njit(cache=True, nogil=True, error_model="numpy")
def sweep_path_spheres(path, radius, scene_of, ptype, params, kind, aabb, prim_start, bounds,
                       min_step, goal):
    """Sweep N spheres of ``radius`` along polylines ``path`` (N, K + 1, 3).

    The march of :func:`sweep_spheres` runs along each polyline's arc length, so the guarantee
    is the same (a step never tunnels; the sphere stops at the last clear sample, at most
    1.5 ``min_step`` short of contact) however the path bends.

    Args:
        scene_of: (N,) scene index of each UAV into the scene batch arrays.
        min_step: floor on the marching step in metres.
        goal: (N, 3) a point per UAV (its destination centre) to measure the path against.

    Returns:
        (end, hit, prim, travelled, nearest): the last clear point (N, 3), the ``HIT_*`` code,
        the primitive index (or -1), the arc length flown to the end point, and the smallest
        distance from ``goal`` to the flown part of the path.
    """
    n, m = path.shape[0], path.shape[1]
    end = np.empty((n, 3))
    hit = np.zeros(n, dtype=np.int64)
    prim_hit = np.full(n, -1, dtype=np.int64)
    travelled = np.zeros(n)
    nearest = np.empty(n)
    cand = np.empty(ptype.shape[0], dtype=np.int64)
    cum = np.zeros(m)
    for u in range(n):
        s = scene_of[u]
        bx = bounds[s, 0]
        by = bounds[s, 1]
        bz = bounds[s, 2]
        ncand = _polyline_candidates(path, u, radius + min_step, s, aabb, prim_start, cum,
                                     cand)
        length = cum[m - 1]
        t = 0.0
        t_safe = 0.0
        j = 0
        while True:
            j, x, y, z = _point_at(path, u, cum, j, t)
            c, code, pi = _clearance(x, y, z, radius, cand, ncand, ptype, params, kind, bx, by,
                                     bz)
            if c < 0.0:
                hit[u] = code
                prim_hit[u] = pi
                break
            t_safe = t
            end[u, 0] = x
            end[u, 1] = y
            end[u, 2] = z
            if t >= length:
                break
            t = min(length, t + max(c - 0.5 * min_step, min_step))
        if hit[u] != HIT_NONE and t_safe == 0.0:
            end[u, 0] = path[u, 0, 0]
            end[u, 1] = path[u, 0, 1]
            end[u, 2] = path[u, 0, 2]
        travelled[u] = t_safe
        # the goal's distance to the flown part: whole segments before t_safe, then the part
        best = math.inf
        for k in range(m - 1):
            if cum[k] > t_safe:
                break
            ax = path[u, k, 0]
            ay = path[u, k, 1]
            az = path[u, k, 2]
            if cum[k + 1] <= t_safe:
                ex, ey, ez = path[u, k + 1, 0], path[u, k + 1, 1], path[u, k + 1, 2]
            else:
                ex, ey, ez = end[u, 0], end[u, 1], end[u, 2]
            vx, vy, vz = ex - ax, ey - ay, ez - az
            wx, wy, wz = goal[u, 0] - ax, goal[u, 1] - ay, goal[u, 2] - az
            L2 = vx * vx + vy * vy + vz * vz
            h = 0.0
            if L2 > 0.0:
                h = min(1.0, max(0.0, (wx * vx + wy * vy + wz * vz) / L2))
            dx, dy, dz = wx - h * vx, wy - h * vy, wz - h * vz
            best = min(best, math.sqrt(dx * dx + dy * dy + dz * dz))
        if best == math.inf:
            best = math.sqrt((goal[u, 0] - end[u, 0]) ** 2 + (goal[u, 1] - end[u, 1]) ** 2
                             + (goal[u, 2] - end[u, 2]) ** 2)
        nearest[u] = best
    return end, hit, prim_hit, travelled, nearest


def sweep_path(scene, path: np.ndarray, radius: float, scene_of: np.ndarray, goal: np.ndarray,
               min_step: float = DEFAULT_MIN_STEP):
    """Python-friendly wrapper of :func:`sweep_path_spheres` for a :class:`SceneBatch`.

    Args:
        path: (N, K + 1, 3) each UAV's flown polyline, start first.
        goal: (N, 3) the point whose distance to the flown part is returned.

    Returns:
        (end, hit, prim, travelled, nearest) as in :func:`sweep_path_spheres`.
    """
    return sweep_path_spheres(np.ascontiguousarray(path, dtype=np.float64), float(radius),
                              np.asarray(scene_of, dtype=np.int64), scene.ptype, scene.params,
                              scene.kind, scene.aabb, scene.prim_start, scene.bounds,
                              float(min_step), np.ascontiguousarray(goal, dtype=np.float64))


@nb.njit(cache=True, nogil=True, error_model="numpy")
def path_clearance_spheres(path, radius, cap, scene_of, ptype, params, kind, aabb, prim_start,
                           bounds, min_step):
    """The smallest clearance of N spheres of ``radius`` along polylines ``path`` (N, K + 1, 3).

    The march samples each polyline at steps of half the clearance (at least ``min_step``), so
    the true smallest clearance is at least three quarters of the smallest sample, and within
    ``min_step`` of it near a contact (distance is 1-Lipschitz). Clearances are capped at
    ``cap``: only primitives within ``cap`` of the path are examined.

    Returns:
        (N,) the smallest sampled clearance, at most ``cap`` (negative: the path touches
        something), and (N,) where along the path it first touches, in vertices (``j + f``:
        a fraction f of the way along segment j; ``inf`` where it never does).
    """
    n, m = path.shape[0], path.shape[1]
    out = np.empty(n)
    contact = np.full(n, np.inf)
    cand = np.empty(ptype.shape[0], dtype=np.int64)
    cum = np.zeros(m)
    for u in range(n):
        s = scene_of[u]
        bx, by, bz = bounds[s, 0], bounds[s, 1], bounds[s, 2]
        ncand = _polyline_candidates(path, u, radius + cap, s, aabb, prim_start, cum, cand)
        length = cum[m - 1]
        best = cap
        t = 0.0
        j = 0
        while True:
            j, x, y, z = _point_at(path, u, cum, j, t)
            c, _, _ = _clearance(x, y, z, radius, cand, ncand, ptype, params, kind, bx, by, bz)
            best = min(best, c)
            if c < 0.0:
                seg = cum[j + 1] - cum[j]
                contact[u] = j + ((t - cum[j]) / seg if seg > 0.0 else 0.0)
                break
            if t >= length:
                break
            t = min(length, t + max(0.5 * c, min_step))
        out[u] = best
    return out, contact


def path_clearance(scene, path: np.ndarray, radius: float, cap: float, scene_of: np.ndarray,
                   min_step: float = DEFAULT_MIN_STEP) -> np.ndarray:
    """Python-friendly wrapper of :func:`path_clearance_spheres` for a :class:`SceneBatch`:
    (N,) the smallest clearance (m, at most ``cap``) of each polyline of ``path``
    (N, K + 1, 3), and where along it each first touches (:func:`path_clearance_spheres`)."""
    return path_clearance_spheres(np.ascontiguousarray(path, dtype=np.float64), float(radius),
                                  float(cap), np.asarray(scene_of, dtype=np.int64), scene.ptype,
                                  scene.params, scene.kind, scene.aabb, scene.prim_start,
                                  scene.bounds, float(min_step))
