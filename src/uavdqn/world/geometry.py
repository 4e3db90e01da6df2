"""Exact geometry of the city's solids, compiled with Numba.

Every obstacle is one of five primitives, stored as a row of :data:`NPARAMS` floats (unused
ones are 0):

=========  ====  ===========================================================
primitive  code  parameters
=========  ====  ===========================================================
box        0     xmin, ymin, zmin, xmax, ymax, zmax
cylinder   1     cx, cy, radius, z0, z1 (vertical; a tree trunk)
sphere     2     cx, cy, cz, radius
cone       3     cx, cy, base radius, base z, apex z (upright; a conifer crown)
prism      4     x0, y0, x1, y1, x2, y2, z0, z1: a vertical prism over a counter-clockwise
                 triangle (one piece of a polygon footprint, :mod:`uavdqn.world.polygon`)
=========  ====  ===========================================================

Two exact queries are defined for each: the Euclidean distance from a point to the solid
(negative or zero inside), used by collision checking and the occupancy grid, and the first
intersection of a ray with the surface, used by the camera. Both the simulator and the renderer
call these same functions, so what the UAV sees is what it can hit.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from uavdqn.world.polygon import triangulate

BOX, CYLINDER, SPHERE, CONE, PRISM = 0, 1, 2, 3, 4

#: Floats per primitive row.
NPARAMS = 8

#: Visual/physical kind of a primitive.
KIND_BUILDING, KIND_TRUNK, KIND_CROWN = 0, 1, 2

_NJIT = {"cache": True, "nogil": True, "error_model": "numpy"}


def city_primitives(city) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Flatten a city's obstacles into primitive arrays.

    Returns:
        (ptype, params, kind, owner): int64 (P,), float64 (P, NPARAMS), int64 (P,) with
        ``KIND_*`` codes, and int64 (P,) with the index into ``city.buildings`` or
        ``city.trees`` that each primitive belongs to. A polygon building is one prism per
        triangle of its footprint. Cached on the city.
    """
    return city.derived(("primitives",), lambda: _primitives(city), route=False)


def tree_columns(city) -> np.ndarray:
    """The city's trees as one float array (T, 9), a row per tree: x, y, trunk radius, trunk
    height, crown radius, centre z, base z, top z, and 1 for a cone (0 for a sphere). Built
    once per layout and kept with it: the primitives and a packed city
    (:func:`uavdqn.world.city.packed_reduction`) are made from it; a packed city holds it."""
    packed = city.__dict__.get("_packed")
    if packed is not None:
        return packed[1]
    return city.derived(("tree_columns",), lambda: np.array(
        [(t.position[0], t.position[1], t.trunk_radius, t.trunk_height, t.crown.radius,
          t.crown.center_z, t.crown.base_z, t.crown.top_z, t.crown.shape == "cone")
         for t in city.trees], dtype=np.float64).reshape(-1, 9), route=False)


def _primitives(city) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    # the rows in order: each building's (one box, or a prism per triangle), then each tree's
    # trunk and crown; columns filled from the objects' fields as whole arrays
    types, kinds, owners, rows = [], [], [], []
    packed = city.__dict__.get("_packed")
    if packed is not None and isinstance(packed[0], np.ndarray):  # boxes as rows
        cx, cy, sx, sy, height = packed[0].T
        n_buildings = len(packed[0])
        box = np.zeros((n_buildings, NPARAMS))
        hx, hy = sx / 2, sy / 2  # as Building.bounds computes them
        box[:, 0], box[:, 1], box[:, 3], box[:, 4], box[:, 5] = \
            cx - hx, cy - hy, cx + hx, cy + hy, height
        rows.append(box)
        types.append(np.full(n_buildings, BOX))
        owners.append(np.arange(n_buildings))
    elif all(b.footprint is None for b in city.buildings):
        n_buildings = len(city.buildings)
        box = np.zeros((n_buildings, NPARAMS))
        box[:, :6] = np.array([b.bounds for b in city.buildings], dtype=np.float64).reshape(-1, 6)
        rows.append(box)
        types.append(np.full(n_buildings, BOX))
        owners.append(np.arange(n_buildings))
    else:  # polygon footprints: a few buildings (OSM, files), one at a time
        for i, b in enumerate(city.buildings):
            if b.footprint is None:
                rows.append(np.array([[*b.bounds, 0.0, 0.0]]))
                types.append(np.array([BOX]))
            else:
                tris = triangulate(b.footprint)
                rows.append(np.array([[*t[0], *t[1], *t[2], 0.0, b.height] for t in tris],
                                     dtype=np.float64).reshape(-1, NPARAMS))
                types.append(np.full(len(tris), PRISM))
            owners.append(np.full(len(rows[-1]), i))
    kinds.append(np.full(sum(len(r) for r in rows), KIND_BUILDING))
    t = tree_columns(city)
    x, y, trunk_r, trunk_h, radius, centre_z, base_z, top_z, cone = t.T
    sphere = cone == 0.0
    pair = np.zeros((len(t), 2, NPARAMS))
    pair[:, :, 0], pair[:, :, 1] = x[:, None], y[:, None]
    pair[:, 0, 2], pair[:, 0, 4] = trunk_r, trunk_h  # the trunk: a cylinder from the ground
    pair[:, 1, 2] = np.where(sphere, centre_z, radius)  # the crown: a sphere or a cone
    pair[:, 1, 3] = np.where(sphere, radius, base_z)
    pair[:, 1, 4] = np.where(sphere, 0.0, top_z)
    rows.append(pair.reshape(-1, NPARAMS))
    types.append(np.stack([np.full(len(t), CYLINDER), np.where(sphere, SPHERE, CONE)],
                          axis=1).ravel())
    kinds.append(np.tile([KIND_TRUNK, KIND_CROWN], len(t)))
    owners.append(np.repeat(np.arange(len(t)), 2))
    return (np.concatenate(types).astype(np.int64), np.concatenate(rows),
            np.concatenate(kinds).astype(np.int64), np.concatenate(owners).astype(np.int64))


@nb.njit(**_NJIT)
def primitive_aabbs(ptype: np.ndarray, params: np.ndarray) -> np.ndarray:
    """Axis-aligned bounds (P, 6) = xmin, ymin, zmin, xmax, ymax, zmax of each primitive."""
    out = np.empty((len(ptype), 6))
    for i in range(len(ptype)):
        p = params[i]
        t = ptype[i]
        if t == BOX:
            out[i, :] = p[:6]
        elif t == PRISM:
            out[i, 0] = min(p[0], p[2], p[4])
            out[i, 1] = min(p[1], p[3], p[5])
            out[i, 2] = p[6]
            out[i, 3] = max(p[0], p[2], p[4])
            out[i, 4] = max(p[1], p[3], p[5])
            out[i, 5] = p[7]
        elif t == SPHERE:
            out[i, 0] = p[0] - p[3]
            out[i, 1] = p[1] - p[3]
            out[i, 2] = p[2] - p[3]
            out[i, 3] = p[0] + p[3]
            out[i, 4] = p[1] + p[3]
            out[i, 5] = p[2] + p[3]
        else:  # a cylinder or a cone: a vertical solid of radius p[2] from z p[3] to p[4]
            out[i, 0] = p[0] - p[2]
            out[i, 1] = p[1] - p[2]
            out[i, 2] = p[3]
            out[i, 3] = p[0] + p[2]
            out[i, 4] = p[1] + p[2]
            out[i, 5] = p[4]
    return out


@nb.njit(**_NJIT)
def _segment_distance_2d(px, py, ax, ay, bx, by):
    dx = bx - ax
    dy = by - ay
    L2 = dx * dx + dy * dy
    t = 0.0
    if L2 > 0.0:
        t = ((px - ax) * dx + (py - ay) * dy) / L2
        t = min(1.0, max(0.0, t))
    qx = ax + t * dx - px
    qy = ay + t * dy - py
    return math.sqrt(qx * qx + qy * qy)


@nb.njit(**_NJIT, inline="always")
def distance_to_primitive(ptype, params, i, x, y, z):
    """Euclidean distance from (x, y, z) to solid primitive ``i`` (<= 0 inside).

    Takes the whole arrays and an index rather than a row: a row slice would touch the
    array's reference count on every call, which parallel threads then contend for.
    """
    code = ptype[i]
    if code == BOX:
        cx = 0.5 * (params[i, 0] + params[i, 3])
        cy = 0.5 * (params[i, 1] + params[i, 4])
        cz = 0.5 * (params[i, 2] + params[i, 5])
        qx = abs(x - cx) - 0.5 * (params[i, 3] - params[i, 0])
        qy = abs(y - cy) - 0.5 * (params[i, 4] - params[i, 1])
        qz = abs(z - cz) - 0.5 * (params[i, 5] - params[i, 2])
        ox = max(qx, 0.0)
        oy = max(qy, 0.0)
        oz = max(qz, 0.0)
        return math.sqrt(ox * ox + oy * oy + oz * oz) + min(max(qx, max(qy, qz)), 0.0)
    if code == CYLINDER:
        dx = x - params[i, 0]
        dy = y - params[i, 1]
        radial = math.sqrt(dx * dx + dy * dy) - params[i, 2]
        below = params[i, 3] - z
        above = z - params[i, 4]
        vert = max(below, above)
        if radial <= 0.0 and vert <= 0.0:
            return max(radial, vert)
        r = max(radial, 0.0)
        v = max(vert, 0.0)
        return math.sqrt(r * r + v * v)
    if code == SPHERE:
        dx = x - params[i, 0]
        dy = y - params[i, 1]
        dz = z - params[i, 2]
        return math.sqrt(dx * dx + dy * dy + dz * dz) - params[i, 3]
    if code == PRISM:
        # triangle x interval: inside, minus the nearer boundary of either factor; outside,
        # the hypotenuse of the two distances (exact for a Cartesian product of convex sets)
        inside = True
        edge = np.inf
        seg = np.inf
        for k in range(3):
            ax = params[i, 2 * k]
            ay = params[i, 2 * k + 1]
            bx = params[i, (2 * k + 2) % 6]
            by = params[i, (2 * k + 3) % 6]
            ex = bx - ax
            ey = by - ay
            el = math.sqrt(ex * ex + ey * ey)
            s = (ex * (y - ay) - ey * (x - ax)) / el  # > 0 on the inner side
            if s < 0.0:
                inside = False
            edge = min(edge, s)
            seg = min(seg, _segment_distance_2d(x, y, ax, ay, bx, by))
        vert = max(params[i, 6] - z, z - params[i, 7])
        if inside and vert <= 0.0:
            return max(-edge, vert)
        r = 0.0 if inside else seg
        v = max(vert, 0.0)
        return math.sqrt(r * r + v * v)
    # cone: work in the half-plane (q = radial distance, h = height above the base)
    dx = x - params[i, 0]
    dy = y - params[i, 1]
    q = math.sqrt(dx * dx + dy * dy)
    h = z - params[i, 3]
    rb = params[i, 2]
    H = params[i, 4] - params[i, 3]
    d_base = _segment_distance_2d(q, h, 0.0, 0.0, rb, 0.0)
    d_slant = _segment_distance_2d(q, h, rb, 0.0, 0.0, H)
    d = min(d_base, d_slant)
    if h >= 0.0 and h <= H and q <= rb * (1.0 - h / H):
        return -d
    return d


@nb.njit(**_NJIT, inline="always")
def ray_primitive(ptype, params, i, ox, oy, oz, dx, dy, dz, tmin):
    """First hit of the ray o + t d (t > tmin) with the surface of primitive ``i``.

    Returns (t, nx, ny, nz): the distance along the (unit) ray and the outward normal, or
    t = inf when the ray misses.
    """
    code = ptype[i]
    inf = np.inf
    if code == BOX:
        t0 = -inf
        t1 = inf
        axis = -1
        sign = 0.0
        for a in range(3):
            o = ox if a == 0 else (oy if a == 1 else oz)
            d = dx if a == 0 else (dy if a == 1 else dz)
            lo = params[i, a]
            hi = params[i, a + 3]
            if d == 0.0:
                if o < lo or o > hi:
                    return inf, 0.0, 0.0, 0.0
                continue
            inv = 1.0 / d
            ta = (lo - o) * inv
            tb = (hi - o) * inv
            s = -1.0
            if ta > tb:
                ta, tb = tb, ta
                s = 1.0
            if ta > t0:
                t0 = ta
                axis = a
                sign = s
            t1 = min(t1, tb)
        if t0 > t1 or t0 <= tmin or axis < 0:
            return inf, 0.0, 0.0, 0.0
        if axis == 0:
            return t0, sign, 0.0, 0.0
        if axis == 1:
            return t0, 0.0, sign, 0.0
        return t0, 0.0, 0.0, sign
    if code == PRISM:
        # Cyrus-Beck clipping against the three edge planes and the floor and roof; the edge
        # normals need no normalising for t, only the normal of the entering plane does
        t0 = -inf
        t1 = inf
        nx = 0.0
        ny = 0.0
        nz = 0.0
        for k in range(5):
            if k < 3:
                ax = params[i, 2 * k]
                ay = params[i, 2 * k + 1]
                px = params[i, (2 * k + 3) % 6] - ay  # (ey, -ex): outward for a ccw edge
                py = ax - params[i, (2 * k + 2) % 6]
                pz = 0.0
                h = px * ax + py * ay
            elif k == 3:
                px = 0.0
                py = 0.0
                pz = 1.0
                h = params[i, 7]
            else:
                px = 0.0
                py = 0.0
                pz = -1.0
                h = -params[i, 6]
            denom = px * dx + py * dy + pz * dz
            num = h - (px * ox + py * oy + pz * oz)
            if denom == 0.0:
                if num < 0.0:
                    return inf, 0.0, 0.0, 0.0
                continue
            t = num / denom
            if denom < 0.0:
                if t > t0:
                    t0 = t
                    nx = px
                    ny = py
                    nz = pz
            elif t < t1:
                t1 = t
            if t0 > t1:
                return inf, 0.0, 0.0, 0.0
        if t0 <= tmin:
            return inf, 0.0, 0.0, 0.0
        if nz == 0.0:
            norm = math.sqrt(nx * nx + ny * ny)
            nx /= norm
            ny /= norm
        return t0, nx, ny, nz
    if code == SPHERE:
        lx = ox - params[i, 0]
        ly = oy - params[i, 1]
        lz = oz - params[i, 2]
        b = lx * dx + ly * dy + lz * dz
        c = lx * lx + ly * ly + lz * lz - params[i, 3] * params[i, 3]
        disc = b * b - c
        if disc < 0.0:
            return inf, 0.0, 0.0, 0.0
        t = -b - math.sqrt(disc)
        if t <= tmin:
            return inf, 0.0, 0.0, 0.0
        r = params[i, 3]
        return t, (lx + t * dx) / r, (ly + t * dy) / r, (lz + t * dz) / r
    best = inf
    nx = 0.0
    ny = 0.0
    nz = 0.0
    lx = ox - params[i, 0]
    ly = oy - params[i, 1]
    if code == CYLINDER:
        r = params[i, 2]
        a = dx * dx + dy * dy
        if a > 0.0:
            b = lx * dx + ly * dy
            c = lx * lx + ly * ly - r * r
            disc = b * b - a * c
            if disc >= 0.0:
                t = (-b - math.sqrt(disc)) / a
                if t > tmin:
                    z = oz + t * dz
                    if z >= params[i, 3] and z <= params[i, 4]:
                        best = t
                        nx = (lx + t * dx) / r
                        ny = (ly + t * dy) / r
                        nz = 0.0
        if dz != 0.0:
            for cap in range(2):
                zc = params[i, 4] if cap == 0 else params[i, 3]
                t = (zc - oz) / dz
                if t > tmin and t < best:
                    qx = lx + t * dx
                    qy = ly + t * dy
                    if qx * qx + qy * qy <= r * r:
                        best = t
                        nx = 0.0
                        ny = 0.0
                        nz = 1.0 if cap == 0 else -1.0
        return best, nx, ny, nz
    # cone, apex up: x^2 + y^2 = k^2 (apex_z - z)^2 for base_z <= z <= apex_z
    rb = params[i, 2]
    zb = params[i, 3]
    zt = params[i, 4]
    k = rb / (zt - zb)
    k2 = k * k
    h = zt - oz
    a = dx * dx + dy * dy - k2 * dz * dz
    b = 2.0 * (lx * dx + ly * dy + k2 * h * dz)
    c = lx * lx + ly * ly - k2 * h * h
    if a != 0.0:
        disc = b * b - 4.0 * a * c
        if disc >= 0.0:
            sq = math.sqrt(disc)
            ta = (-b - sq) / (2.0 * a)
            tb = (-b + sq) / (2.0 * a)
            if ta > tb:
                ta, tb = tb, ta
            for root in range(2):
                t = ta if root == 0 else tb
                if t > tmin and t < best:
                    z = oz + t * dz
                    if z >= zb and z <= zt:
                        qx = lx + t * dx
                        qy = ly + t * dy
                        hh = zt - z
                        gx = qx
                        gy = qy
                        gz = k2 * hh
                        gn = math.sqrt(gx * gx + gy * gy + gz * gz)
                        if gn > 0.0:
                            best = t
                            nx = gx / gn
                            ny = gy / gn
                            nz = gz / gn
    elif b != 0.0:
        t = -c / b
        if t > tmin:
            z = oz + t * dz
            if z >= zb and z <= zt:
                best = t
                nx = 0.0
                ny = 0.0
                nz = 1.0
    if dz != 0.0:
        t = (zb - oz) / dz
        if t > tmin and t < best:
            qx = lx + t * dx
            qy = ly + t * dy
            if qx * qx + qy * qy <= rb * rb:
                best = t
                nx = 0.0
                ny = 0.0
                nz = -1.0
    return best, nx, ny, nz


@nb.njit(**_NJIT)
def _nearest(ptype, params, x, y, z):
    best = np.inf
    idx = -1
    for i in range(ptype.shape[0]):
        d = distance_to_primitive(ptype, params, i, x, y, z)
        if d < best:
            best = d
            idx = i
    return best, idx


@nb.njit(**_NJIT)
def distances_to_obstacles(ptype, params, points):
    """Distance from each of the points (M, 3) to the nearest primitive."""
    out = np.empty(points.shape[0])
    for m in range(points.shape[0]):
        out[m] = _nearest(ptype, params, points[m, 0], points[m, 1], points[m, 2])[0]
    return out


def obstacle_clearance(city, point) -> tuple[float, int, str | None]:
    """Distance from ``point`` to the nearest building or tree of ``city``.

    Returns:
        (distance, index, kind): the distance in metres (<= 0 inside), the index into
        ``city.buildings`` or ``city.trees``, and ``"building"``/``"tree"`` (None and
        inf when the city is empty).
    """
    ptype, params, kind, owner = city_primitives(city)
    if len(ptype) == 0:
        return math.inf, -1, None
    d, i = _nearest(ptype, params, float(point[0]), float(point[1]), float(point[2]))
    return float(d), int(owner[i]), ("building" if kind[i] == KIND_BUILDING else "tree")
