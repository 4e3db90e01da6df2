"""Brute-force NumPy references for the geometry kernels, written independently of them.

Every ray is tested against every primitive (no grid); every point against every primitive
through densely sampled surfaces. Slow, simple, and only for tests.
"""

from __future__ import annotations

import itertools

import numpy as np

from uavdqn.world.city import City

INF = np.inf


def _first_positive(*candidates):
    """Element-wise smallest positive value among candidate arrays (inf if none)."""
    out = np.full(candidates[0].shape, INF)
    for c in candidates:
        c = np.where(np.isfinite(c) & (c > 1e-6), c, INF)
        out = np.minimum(out, c)
    return out


def ray_depth_reference(city: City, origins: np.ndarray, dirs: np.ndarray, far: float,
                        beacon_angle: float) -> np.ndarray:
    """Distance along each unit ray to the first thing it meets (or ``far``)."""
    o = origins
    d = dirs
    best = np.full(len(o), INF)
    with np.errstate(divide="ignore", invalid="ignore"):
        # ground plane z = 0
        tg = np.where(d[:, 2] < 0, -o[:, 2] / d[:, 2], INF)
        best = np.minimum(best, tg)
        for b in city.buildings:
            if b.footprint is not None:
                best = np.minimum(best, _ray_polygon_prism(o, d, b.footprint, b.height))
                continue
            lo = np.array(b.bounds[:3])
            hi = np.array(b.bounds[3:])
            t1 = (lo - o) / d
            t2 = (hi - o) / d
            tnear = np.nanmax(np.minimum(t1, t2), axis=1)
            tfar = np.nanmin(np.maximum(t1, t2), axis=1)
            hit = (tnear <= tfar) & (tnear > 1e-6)
            best = np.minimum(best, np.where(hit, tnear, INF))
        for t in city.trees:
            cx, cy = t.position
            lx, ly = o[:, 0] - cx, o[:, 1] - cy
            # trunk side
            a = d[:, 0] ** 2 + d[:, 1] ** 2
            bq = 2 * (lx * d[:, 0] + ly * d[:, 1])
            cq = lx ** 2 + ly ** 2 - t.trunk_radius ** 2
            disc = bq ** 2 - 4 * a * cq
            ts = (-bq - np.sqrt(disc)) / (2 * a)
            zs = o[:, 2] + ts * d[:, 2]
            side = np.where((disc >= 0) & (zs >= 0) & (zs <= t.trunk_height), ts, INF)
            tc = (t.trunk_height - o[:, 2]) / d[:, 2]
            qx, qy = lx + tc * d[:, 0], ly + tc * d[:, 1]
            cap = np.where(qx ** 2 + qy ** 2 <= t.trunk_radius ** 2, tc, INF)
            best = np.minimum(best, _first_positive(side, cap))
            c = t.crown
            if c.shape == "sphere":
                lz = o[:, 2] - c.center_z
                bq = lx * d[:, 0] + ly * d[:, 1] + lz * d[:, 2]
                cq = lx ** 2 + ly ** 2 + lz ** 2 - c.radius ** 2
                disc = bq ** 2 - cq
                ts = -bq - np.sqrt(disc)
                best = np.minimum(best, _first_positive(np.where(disc >= 0, ts, INF)))
            else:
                k = c.radius / (c.top_z - c.base_z)
                h = c.top_z - o[:, 2]
                a = d[:, 0] ** 2 + d[:, 1] ** 2 - k * k * d[:, 2] ** 2
                bq = 2 * (lx * d[:, 0] + ly * d[:, 1] + k * k * h * d[:, 2])
                cq = lx ** 2 + ly ** 2 - (k * h) ** 2
                disc = bq ** 2 - 4 * a * cq
                roots = []
                for sgn in (-1, 1):
                    ts = (-bq + sgn * np.sqrt(disc)) / (2 * a)
                    zs = o[:, 2] + ts * d[:, 2]
                    roots.append(np.where((disc >= 0) & (zs >= c.base_z) & (zs <= c.top_z),
                                          ts, INF))
                tb = (c.base_z - o[:, 2]) / d[:, 2]
                qx, qy = lx + tb * d[:, 0], ly + tb * d[:, 1]
                base = np.where(qx ** 2 + qy ** 2 <= c.radius ** 2, tb, INF)
                best = np.minimum(best, _first_positive(*roots, base))
        # destination beacon: a sphere of radius max(R, distance x beacon_angle)
        dest = np.array(city.destination.position)
        lvec = dest - o
        tcen = (lvec * d).sum(axis=1)
        d2 = (lvec ** 2).sum(axis=1) - tcen ** 2
        r = np.maximum(city.destination.radius, tcen * beacon_angle)
        tb = tcen - np.sqrt(np.maximum(r * r - d2, 0))
        beacon = np.where((tcen > 0) & (d2 <= r * r), np.maximum(tb, 0), INF)
        best = np.minimum(best, beacon)
    return np.minimum(best, far)


def inside_polygon(px: np.ndarray, py: np.ndarray, ring) -> np.ndarray:
    """Even-odd point-in-polygon test, vectorised over points."""
    inside = np.zeros(px.shape, bool)
    for (x0, y0), (x1, y1) in zip(ring, [*ring[1:], ring[0]], strict=True):
        crosses = (y0 > py) != (y1 > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (xc > px)
    return inside


def _ray_polygon_prism(o: np.ndarray, d: np.ndarray, ring, height: float) -> np.ndarray:
    """First hit of each ray with a prism over a polygon: every wall quad, then the roof at
    ``height`` where the ray crosses it inside the polygon (no triangulation involved)."""
    best = np.full(len(o), INF)
    for (ax, ay), (bx, by) in zip(ring, [*ring[1:], ring[0]], strict=True):
        ex, ey = bx - ax, by - ay
        den = d[:, 0] * ey - d[:, 1] * ex
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((ax - o[:, 0]) * ey - (ay - o[:, 1]) * ex) / den
            u = ((ax - o[:, 0]) * d[:, 1] - (ay - o[:, 1]) * d[:, 0]) / den
        z = o[:, 2] + t * d[:, 2]
        ok = (den != 0) & (u >= 0) & (u <= 1) & (z >= 0) & (z <= height)
        best = np.minimum(best, _first_positive(np.where(ok, t, INF)))
    with np.errstate(divide="ignore", invalid="ignore"):
        tr = (height - o[:, 2]) / d[:, 2]
    roof = inside_polygon(o[:, 0] + tr * d[:, 0], o[:, 1] + tr * d[:, 1], ring)
    return np.minimum(best, _first_positive(np.where(roof, tr, INF)))


def polygon_city() -> City:
    """A hand-made uavdqn.city/2 map of concave and rotated footprints: an L, a U whose
    courtyard opens to the west, a rotated rectangle, a thin diagonal wall, a pentagon written
    clockwise, a box and two trees."""
    return City.from_dict({
        "format": "uavdqn.city/2", "name": "polygons", "size": [80.0, 60.0, 30.0],
        "buildings": [
            {"footprint": [[5, 5], [25, 5], [25, 12], [12, 12], [12, 25], [5, 25]],
             "height": 18.0},
            {"footprint": [[40, 30], [60, 30], [60, 50], [40, 50], [40, 45], [54, 45],
                           [54, 35], [40, 35]], "height": 12.0},
            {"footprint": [[66.0, 8.0], [74.0, 14.0], [70.4, 18.8], [62.4, 12.8]],
             "height": 25.0},
            {"footprint": [[30.0, 5.0], [30.4, 5.0], [45.4, 20.0], [45.0, 20.0]],
             "height": 9.0},
            {"footprint": [[15, 40], [10, 47], [15, 54], [22, 50], [22, 42]], "height": 7.5},
            {"center": [70.0, 40.0], "size": [6.0, 10.0], "height": 14.0},
        ],
        "trees": [
            {"position": [32.0, 45.0], "trunk_radius": 0.3, "trunk_height": 3.0,
             "crown": {"shape": "sphere", "radius": 2.0, "center_z": 4.6}},
            {"position": [48.0, 40.0], "trunk_radius": 0.25, "trunk_height": 2.5,
             "crown": {"shape": "cone", "radius": 1.5, "base_z": 2.0, "top_z": 7.0}},
        ],
        "start": {"position": [3.0, 3.0, 4.0], "yaw_deg": 45.0},
        "destination": {"position": [50.0, 40.0, 10.0], "radius": 2.0},
    })


def camera_rays(position, yaw: float, pitch: float, width: int, height: int,
                fov_deg: float, projection: str = "pinhole") -> np.ndarray:
    """Unit ray directions (H*W, 3), row-major from the top-left pixel.

    ``pinhole``: through the points of a flat image plane at distance 1. ``cylindrical``:
    through the points of a unit cylinder around the vertical axis, columns at evenly spaced
    azimuths across the fov, rows evenly spaced in height, square pixels at the centre.
    """
    half = np.radians(fov_deg) / 2
    f = np.array([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), np.sin(pitch)])
    r = np.array([np.sin(yaw), -np.cos(yaw), 0.0])
    u = np.cross(r, f)
    cols = 2 * (np.arange(width) + 0.5) / width - 1
    if projection == "pinhole":
        tv = np.tan(half) * height / width
        fwd, side = np.ones(width), cols * np.tan(half)
    else:
        tv = half * height / width
        azimuth = cols * half
        fwd, side = np.cos(azimuth), np.sin(azimuth)
    rows = (1 - 2 * (np.arange(height) + 0.5) / height) * tv
    dirs = (np.tile(fwd, height)[:, None] * f[None] + np.tile(side, height)[:, None] * r[None]
            + np.repeat(rows, width)[:, None] * u[None])
    return dirs / np.linalg.norm(dirs, axis=1, keepdims=True)


def sample_surface(city: City, spacing: float = 0.05) -> np.ndarray:
    """Points densely covering the surface of every obstacle (for brute-force distances)."""
    pts = []
    for b in city.buildings:
        if b.footprint is not None:
            pts.append(_sample_polygon_prism(b.footprint, b.height, spacing))
            continue
        x0, y0, z0, x1, y1, z1 = b.bounds
        xs = np.linspace(x0, x1, max(2, int((x1 - x0) / spacing) + 1))
        ys = np.linspace(y0, y1, max(2, int((y1 - y0) / spacing) + 1))
        zs = np.linspace(z0, z1, max(2, int((z1 - z0) / spacing) + 1))
        for fixed, (a, bb) in (("x", (ys, zs)), ("y", (xs, zs)), ("z", (xs, ys))):
            A, B = np.meshgrid(a, bb)
            A, B = A.ravel(), B.ravel()
            if fixed == "x":
                pts += [np.stack([np.full_like(A, x0), A, B], 1),
                        np.stack([np.full_like(A, x1), A, B], 1)]
            elif fixed == "y":
                pts += [np.stack([A, np.full_like(A, y0), B], 1),
                        np.stack([A, np.full_like(A, y1), B], 1)]
            else:
                pts += [np.stack([A, B, np.full_like(A, z1)], 1)]
    for t in city.trees:
        pts.append(_revolve(t.position, [(t.trunk_radius, 0.0), (t.trunk_radius, t.trunk_height),
                                         (0.0, t.trunk_height)], spacing))
        c = t.crown
        if c.shape == "sphere":
            ang = np.linspace(-np.pi / 2, np.pi / 2, max(8, int(np.pi * c.radius / spacing)))
            prof = [(c.radius * np.cos(a), c.center_z + c.radius * np.sin(a)) for a in ang]
        else:
            prof = [(0.0, c.base_z), (c.radius, c.base_z), (0.0, c.top_z)]
        pts.append(_revolve(t.position, prof, spacing))
    return np.concatenate(pts)


def _sample_polygon_prism(ring, height: float, spacing: float) -> np.ndarray:
    """Points on the walls and the roof of a prism over a polygon."""
    out = []
    zs = np.linspace(0, height, max(2, int(height / spacing) + 1))
    for (ax, ay), (bx, by) in zip(ring, [*ring[1:], ring[0]], strict=True):
        s = np.linspace(0, 1, max(2, int(np.hypot(bx - ax, by - ay) / spacing) + 1))
        S, Z = np.meshgrid(s, zs)
        out.append(np.stack([ax + S.ravel() * (bx - ax), ay + S.ravel() * (by - ay), Z.ravel()],
                            1))
    xs, ys = np.array(ring).T
    gx, gy = np.meshgrid(np.arange(xs.min(), xs.max() + spacing, spacing),
                         np.arange(ys.min(), ys.max() + spacing, spacing))
    keep = inside_polygon(gx.ravel(), gy.ravel(), ring)
    out.append(np.stack([gx.ravel()[keep], gy.ravel()[keep], np.full(keep.sum(), height)], 1))
    return np.concatenate(out)


def _revolve(centre, profile, spacing):
    """Sample the surface of revolution of a polyline profile [(radius, z), ...]."""
    out = []
    for (r0, z0), (r1, z1) in itertools.pairwise(profile):
        n = max(2, int(np.hypot(r1 - r0, z1 - z0) / spacing) + 1)
        for s in np.linspace(0, 1, n):
            r, z = r0 + s * (r1 - r0), z0 + s * (z1 - z0)
            m = max(4, int(2 * np.pi * r / spacing) + 1)
            a = np.linspace(0, 2 * np.pi, m, endpoint=False)
            out.append(np.stack([centre[0] + r * np.cos(a), centre[1] + r * np.sin(a),
                                 np.full(m, z)], 1))
    return np.concatenate(out)


def clearance(city: City, pts: np.ndarray, radius: float) -> np.ndarray:
    """Clearance (distance minus ``radius``) of points (M, 3) to everything a UAV can hit: the
    primitives (by the exact distance kernel, itself checked against this module's sampled
    surfaces in ``test_geometry.py``), the ground, the ceiling and the map's edges."""
    from uavdqn.world.geometry import city_primitives, distances_to_obstacles

    ptype, params, _, _ = city_primitives(city)
    obst = distances_to_obstacles(ptype, params, np.ascontiguousarray(pts))
    walls = np.minimum.reduce([pts[:, 2], city.ceiling - pts[:, 2], pts[:, 0],
                               city.size[0] - pts[:, 0], pts[:, 1], city.size[1] - pts[:, 1]])
    return np.minimum(obst, walls) - radius


def dense_polyline(path: np.ndarray, length: float | None = None,
                   per_metre: int = 200) -> np.ndarray:
    """Points every 1 / ``per_metre`` m along the first ``length`` metres of polyline ``path``
    (K + 1, 3) (default: all of it)."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    length = cum[-1] if length is None else length
    s = np.linspace(0.0, length, max(2, int(per_metre * length)))
    return np.stack([np.interp(s, cum, path[:, k]) for k in range(3)], axis=1)
