"""Batched camera ray casting over the city's 2D grid, compiled with Numba.

One call renders N cameras. A ray walks the scene's x/y grid cell by cell (a 2D DDA, Amanatides
and Woo), skips cells whose contents are all below it, and intersects the few primitives listed
in the others exactly (:func:`uavdqn.world.geometry.ray_primitive`), stopping at the first cell
that contains the nearest hit.

Two kernels share that logic. For a level camera (pitch 0, the UAV's own view) every ray of a
pixel column lies in one vertical plane and crosses the same cells in the same order, so
:func:`render_level` walks the grid once per column for all its rays and retires each ray when
it is done (the classic 2.5D column coherence); this is most of the renderer's speed.
:func:`render_batch` traces each ray on its own and handles any pitch (the chase view).

Flat colours by object class with a key and a fill light, a checkered ground (a motion cue for
the agent), a sky gradient and light haze. The destination is an emissive yellow
beacon that never shrinks below ``beacon_min_pixels`` on screen, so it is visible from afar, but
it is still hidden behind obstacles.

The per-pixel functions are inlined at Numba level (``inline="always"``): passed a dozen
arrays, a non-inlined call costs more than the geometry it does (docs/benchmarks.md,
"Measured design choices").

Why by hand: the renderer is the core of this project's speed (the paper grabbed Unity frames
from the X server); a general rasteriser or a GPU API would be slower on a 2-core CPU for 84x84
frames of a scene made only of boxes, cylinders, spheres and cones.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from uavdqn.world.geometry import KIND_BUILDING, KIND_TRUNK, ray_primitive

#: Output modes of :func:`render_batch`.
MODE_GRAY, MODE_RGB, MODE_DEPTH = 0, 1, 2
#: What a pixel shows.
(CLASS_SKY, CLASS_GROUND, CLASS_BUILDING, CLASS_TRUNK, CLASS_CROWN, CLASS_BEACON,
 CLASS_UAV) = range(7)

_RUNS = 64  # render_level's runs of columns: scratch arrays are allocated once per run
_FAST = {"nsz", "arcp", "contract", "afn", "reassoc"}  # no nnan/ninf: misses are inf


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def dda_start(ox, oy, dx, dy, t_lo, t_hi, cs, gnx, gny):
    """Clip the 2D ray o + t (dx, dy) to the grid and set up its cell walk.

    Returns (ok, t0, t1, ix, iy, step_x, step_y, next_x, next_y, delta_x, delta_y): the
    parameter range inside the grid, the first cell, and the parameters at which the walk next
    crosses an x or a y cell boundary and how much they grow per cell.
    """
    inf = np.inf
    gx1 = gnx * cs
    gy1 = gny * cs
    t0 = t_lo
    t1 = t_hi
    ok = True
    if dx != 0.0:
        ta = -ox / dx
        tb = (gx1 - ox) / dx
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
    elif ox < 0.0 or ox > gx1:
        ok = False
    if dy != 0.0:
        ta = -oy / dy
        tb = (gy1 - oy) / dy
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
    elif oy < 0.0 or oy > gy1:
        ok = False
    ok = ok and t0 < t1
    ix = min(gnx - 1, max(0, int((ox + dx * t0) / cs)))
    iy = min(gny - 1, max(0, int((oy + dy * t0) / cs)))
    step_x = 1 if dx > 0.0 else -1
    step_y = 1 if dy > 0.0 else -1
    if dx != 0.0:
        next_x = ((ix + (1 if dx > 0.0 else 0)) * cs - ox) / dx
        delta_x = cs / abs(dx)
    else:
        next_x = inf
        delta_x = inf
    if dy != 0.0:
        next_y = ((iy + (1 if dy > 0.0 else 0)) * cs - oy) / dy
        delta_y = cs / abs(dy)
    else:
        next_y = inf
        delta_y = inf
    return ok, t0, t1, ix, iy, step_x, step_y, next_x, next_y, delta_x, delta_y


@nb.njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy", inline="always")
def hit_cell(c, ox, oy, oz, dx, dy, dz, best, cls, prim, nx, ny, nz, ptype, params, kind,
             cell_start, cell_items):
    """Intersect one ray with the primitives of grid cell ``c``; keep the nearest hit."""
    for k in range(cell_start[c], cell_start[c + 1]):
        p = cell_items[k]
        t, hx, hy, hz = ray_primitive(ptype, params, p, ox, oy, oz, dx, dy, dz, 1e-6)
        if t < best:
            best = t
            prim = p
            nx = hx
            ny = hy
            nz = hz
            kd = kind[p]
            if kd == KIND_BUILDING:
                cls = CLASS_BUILDING
            elif kd == KIND_TRUNK:
                cls = CLASS_TRUNK
            else:
                cls = CLASS_CROWN
    return best, cls, prim, nx, ny, nz


@nb.njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy", inline="always")
def beacon_and_marker(ox, oy, oz, dx, dy, dz, best, cls, prim, nx, ny, nz, bx, by, bz, br,
                      beacon_angle, mx, my, mz, mr):
    """Add the destination beacon (never thinner than ``beacon_angle`` radians of radius) and
    the UAV marker sphere (radius ``mr``; 0 for none) to a ray's nearest hit."""
    lx = bx - ox
    ly = by - oy
    lz = bz - oz
    tc = lx * dx + ly * dy + lz * dz
    if tc > 0.0:
        d2 = lx * lx + ly * ly + lz * lz - tc * tc
        r = max(br, tc * beacon_angle)
        if d2 <= r * r:
            t = tc - math.sqrt(r * r - d2)
            if t < best:
                best = max(t, 0.0)
                cls = CLASS_BEACON
                prim = -1
    if mr > 0.0:
        lx = ox - mx
        ly = oy - my
        lz = oz - mz
        b = lx * dx + ly * dy + lz * dz
        cc = lx * lx + ly * ly + lz * lz - mr * mr
        disc = b * b - cc
        if disc >= 0.0:
            t = -b - math.sqrt(disc)
            if 0.0 < t < best:
                best = t
                cls = CLASS_UAV
                prim = -1
                nx = (lx + t * dx) / mr
                ny = (ly + t * dy) / mr
                nz = (lz + t * dz) / mr
    return best, cls, prim, nx, ny, nz


@nb.njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy", inline="always")
def trace_ray(ox, oy, oz, dx, dy, dz, s, t_max, beacon_angle, mx, my, mz, mr,
              ptype, params, kind, dest, max_height, grid_cell, grid_n,
              cell_offset, cell_start, cell_items, cell_max_height):
    """Nearest hit of one unit ray in scene ``s``.

    Returns (t, class, primitive, nx, ny, nz); t = t_max and class sky on a miss.
    """
    best = t_max
    cls = CLASS_SKY
    prim = -1
    nx = 0.0
    ny = 0.0
    nz = 1.0
    if dz < 0.0:
        tg = -oz / dz
        if tg < best:
            best = tg
            cls = CLASS_GROUND
    cs = grid_cell[s]
    gnx = grid_n[s, 0]
    gny = grid_n[s, 1]
    coff = cell_offset[s]
    top = max_height[s]
    ok, t0, t1, ix, iy, step_x, step_y, nxt_x, nxt_y, dt_x, dt_y = dda_start(
        ox, oy, dx, dy, 0.0, best, cs, gnx, gny)
    if ok and not (dz >= 0.0 and oz > top):
        t_enter = t0
        while True:
            t_exit = min(min(nxt_x, nxt_y), t1)
            za = oz + dz * t_enter
            zb = oz + dz * t_exit
            c = coff + iy * gnx + ix
            if min(za, zb) <= cell_max_height[c]:
                best, cls, prim, nx, ny, nz = hit_cell(
                    c, ox, oy, oz, dx, dy, dz, best, cls, prim, nx, ny, nz, ptype, params,
                    kind, cell_start, cell_items)
            if best <= t_exit or t_exit >= t1:
                break
            if dz >= 0.0 and zb > top:
                break
            if nxt_x < nxt_y:
                ix += step_x
                t_enter = nxt_x
                nxt_x += dt_x
                if ix < 0 or ix >= gnx:
                    break
            else:
                iy += step_y
                t_enter = nxt_y
                nxt_y += dt_y
                if iy < 0 or iy >= gny:
                    break
    return beacon_and_marker(ox, oy, oz, dx, dy, dz, best, cls, prim, nx, ny, nz, dest[s, 0],
                             dest[s, 1], dest[s, 2], dest[s, 3], beacon_angle, mx, my, mz, mr)


@nb.njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy", inline="always")
def shade(cls, prim, t, ox, oy, dx, dy, dz, nx, ny, nz, tint, bounds_x, bounds_y, t_max):
    """RGB colour (0..1) of a hit."""
    if cls == CLASS_SKY:
        up = max(0.0, dz)
        return 0.62 - 0.27 * up, 0.72 - 0.17 * up, 0.85 - 0.0 * up
    if cls == CLASS_BEACON:
        return 1.0, 1.0, 0.55
    # a key light from the south-west and above, and a weaker fill light from the opposite side
    key = max(0.0, -0.45 * nx - 0.30 * ny + 0.84 * nz)
    fill = max(0.0, 0.55 * nx + 0.45 * ny)
    lum = 0.50 + 0.45 * key + 0.20 * fill
    if cls == CLASS_GROUND:
        gx = ox + dx * t
        gy = oy + dy * t
        checker = (math.floor(gx / 10.0) + math.floor(gy / 10.0)) & 1
        base = 0.36 + 0.06 * checker
        if gx < 0.0 or gy < 0.0 or gx > bounds_x or gy > bounds_y:
            base = 0.22
        r = base
        g = base * 1.05
        b = base * 0.92
    elif cls == CLASS_BUILDING:
        w = tint[prim]
        r = 0.70 * w
        g = 0.66 * w
        b = 0.60 * w
    elif cls == CLASS_TRUNK:
        r = 0.40
        g = 0.27
        b = 0.16
    elif cls == CLASS_CROWN:
        w = tint[prim]
        r = 0.18 * w
        g = 0.50 * w
        b = 0.17 * w
    else:  # the UAV
        r = 0.95
        g = 0.15
        b = 0.10
    r *= lum
    g *= lum
    b *= lum
    haze = min(0.55, max(0.0, (t - 60.0) / 400.0))
    return r + (0.62 - r) * haze, g + (0.72 - g) * haze, b + (0.85 - b) * haze


@nb.njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy", inline="always")
def write_pixel(mode, out_u8, out_depth, n, i, j, t, cls, prim, ox, oy, dx, dy, dz, nx, ny,
                nz, tint, bounds_x, bounds_y, t_max):
    """Store one pixel: depth in metres, or the shaded colour as gray or RGB bytes."""
    if mode == MODE_DEPTH:
        out_depth[n, i, j] = min(t, t_max)
        return
    r, g, b = shade(cls, prim, t, ox, oy, dx, dy, dz, nx, ny, nz, tint, bounds_x, bounds_y,
                    t_max)
    if mode == MODE_GRAY:
        out_u8[n, i, j, 0] = np.uint8(min(255.0, (0.299 * r + 0.587 * g + 0.114 * b) * 255.0
                                          + 0.5))
    else:
        out_u8[n, i, j, 0] = np.uint8(min(255.0, r * 255.0 + 0.5))
        out_u8[n, i, j, 1] = np.uint8(min(255.0, g * 255.0 + 0.5))
        out_u8[n, i, j, 2] = np.uint8(min(255.0, b * 255.0 + 0.5))


@nb.njit(cache=True, inline="always")
def image_size(mode, out_u8, out_depth):
    """(H, W) of the output array the mode writes."""
    if mode == MODE_DEPTH:
        return out_depth.shape[1], out_depth.shape[2]
    return out_u8.shape[1], out_u8.shape[2]


@nb.njit(cache=True, parallel=True, fastmath=_FAST, error_model="numpy")
def render_batch(cam_pos, cam_yaw, cam_pitch, scene_of, markers, col_dir, tan_v, mode, t_max,
                 beacon_angle, ptype, params, kind, tint, bounds, dest,
                 max_height, grid_cell, grid_n, cell_offset, cell_start, cell_items,
                 cell_max_height, out_u8, out_depth):
    """Render N cameras of any pitch, one ray at a time, into ``out_u8`` (N, H, W, C) or
    ``out_depth`` (N, H, W).

    Args:
        cam_pos: (N, 3); cam_yaw, cam_pitch: (N,) radians; scene_of: (N,) scene indices.
        markers: (N, 4) sphere drawn as the UAV (x, y, z, radius; radius 0 for none).
        col_dir: (W, 2) the lens, column by column: pixel column j looks along
            ``col_dir[j, 0] * forward + col_dir[j, 1] * right`` (see
            :func:`uavdqn.render.camera.lens_columns`).
        tan_v: vertical extent: row i is raised by ``(1 - 2 (i + 0.5) / H) * tan_v`` times
            the up vector, relative to that horizontal direction of length sqrt(c^2 + s^2).
        mode: MODE_GRAY (C = 1), MODE_RGB (C = 3) or MODE_DEPTH (metres, sky = t_max).
        t_max: far plane in metres.
        beacon_angle: smallest angular radius (radians) at which the destination is drawn.
    """
    n_cam = cam_pos.shape[0]
    H, W = image_size(mode, out_u8, out_depth)
    for job in nb.prange(n_cam * H):
        n = job // H
        i = job % H
        s = scene_of[n]
        cy = math.cos(cam_yaw[n])
        sy = math.sin(cam_yaw[n])
        cp = math.cos(cam_pitch[n])
        sp = math.sin(cam_pitch[n])
        fx = cy * cp
        fy = sy * cp
        fz = sp
        rx = sy
        ry = -cy
        ux = -cy * sp
        uy = -sy * sp
        uz = cp
        ox = cam_pos[n, 0]
        oy = cam_pos[n, 1]
        oz = cam_pos[n, 2]
        v = (1.0 - 2.0 * (i + 0.5) / H) * tan_v
        mx = markers[n, 0]
        my = markers[n, 1]
        mz = markers[n, 2]
        mr = markers[n, 3]
        for j in range(W):
            c = col_dir[j, 0]
            h = col_dir[j, 1]
            dx = c * fx + h * rx + v * ux
            dy = c * fy + h * ry + v * uy
            dz = c * fz + v * uz
            inv = 1.0 / math.sqrt(dx * dx + dy * dy + dz * dz)
            dx *= inv
            dy *= inv
            dz *= inv
            t, cls, prim, hx, hy, hz = trace_ray(
                ox, oy, oz, dx, dy, dz, s, t_max, beacon_angle, mx, my, mz, mr, ptype, params,
                kind, dest, max_height, grid_cell, grid_n, cell_offset, cell_start, cell_items,
                cell_max_height)
            write_pixel(mode, out_u8, out_depth, n, i, j, t, cls, prim, ox, oy, dx, dy, dz, hx,
                        hy, hz, tint, bounds[s, 0], bounds[s, 1], t_max)


@nb.njit(cache=True, parallel=True, fastmath=_FAST, error_model="numpy")
def render_level(cam_pos, cam_yaw, scene_of, markers, col_dir, tan_v, mode, t_max,
                 beacon_angle, ptype, params, kind, tint, bounds, dest,
                 max_height, grid_cell, grid_n, cell_offset, cell_start, cell_items,
                 cell_max_height, out_u8, out_depth):
    """Render N level cameras (pitch 0) column by column; same arguments and result as
    :func:`render_batch` without ``cam_pitch``.

    All rays of a column share one horizontal direction, so the column walks the grid once,
    parametrised by horizontal distance u; ray i is at height oz + u tan(elevation_i) and at
    distance t = u sec(elevation_i) along itself. Each cell is offered to the rays low enough
    to meet what it holds, and a ray retires once its nearest hit lies before the cell's near
    edge, or it rises above everything further on.

    The rows' slopes fall from the top row to the bottom one, so the rays that meet a cell
    are the rows below some row: each cell is offered from the bottom row up, stopping at the
    first ray that passes above it. A ray's retirement is checked when a cell is next offered
    to it, with the cell's near edge, the far edge of the cell before: it retires exactly where
    a check after every cell would retire it, so each ray meets the same cells. The columns are
    split into ``_RUNS`` runs shared among the threads; each run allocates its scratch arrays
    once.
    """
    n_cam = cam_pos.shape[0]
    H, W = image_size(mode, out_u8, out_depth)
    jobs = n_cam * W
    runs = max(1, min(jobs, _RUNS))
    most_cells = 2
    for sc in range(grid_n.shape[0]):
        most_cells = max(most_cells, grid_n[sc, 0] + grid_n[sc, 1] + 2)
    for run in nb.prange(runs):
        best = np.empty(H)
        cls = np.empty(H, dtype=np.int64)
        prim = np.empty(H, dtype=np.int64)
        normal = np.empty((H, 3))
        slope = np.empty(H)
        secant = np.empty(H)
        done = np.empty(H, dtype=np.bool_)
        path = np.empty(most_cells, dtype=np.int64)
        u_out = np.empty(most_cells)
        rest_top = np.empty(most_cells + 1)
        for job in range(run * jobs // runs, (run + 1) * jobs // runs):
            n = job // W
            j = job % W
            s = scene_of[n]
            cy = math.cos(cam_yaw[n])
            sy = math.sin(cam_yaw[n])
            ox = cam_pos[n, 0]
            oy = cam_pos[n, 1]
            oz = cam_pos[n, 2]
            c = col_dir[j, 0]
            h = col_dir[j, 1]
            L = math.sqrt(c * c + h * h)
            hx = (c * cy + h * sy) / L
            hy = (c * sy - h * cy) / L
            for i in range(H):
                slope[i] = (1.0 - 2.0 * (i + 0.5) / H) * tan_v / L
                secant[i] = math.sqrt(1.0 + slope[i] * slope[i])
                best[i] = t_max
                cls[i] = CLASS_SKY
                prim[i] = -1
                normal[i, 0] = 0.0
                normal[i, 1] = 0.0
                normal[i, 2] = 1.0
                done[i] = False
                if slope[i] < 0.0:
                    tg = -oz / slope[i] * secant[i]
                    if tg < best[i]:
                        best[i] = tg
                        cls[i] = CLASS_GROUND
            cs = grid_cell[s]
            gnx = grid_n[s, 0]
            gny = grid_n[s, 1]
            coff = cell_offset[s]
            ok, u0, u1, ix, iy, step_x, step_y, nxt_x, nxt_y, du_x, du_y = dda_start(
                ox, oy, hx, hy, 0.0, t_max, cs, gnx, gny)
            # Pass 1: the column's cells in order, where it leaves each, and the tallest thing in
            # the rest of the path, so a rising ray retires as soon as it is above all of it.
            n_path = 0
            while ok:
                path[n_path] = coff + iy * gnx + ix
                u_out[n_path] = min(min(nxt_x, nxt_y), u1)
                n_path += 1
                if u_out[n_path - 1] >= u1:
                    break
                if nxt_x < nxt_y:
                    ix += step_x
                    nxt_x += du_x
                    if ix < 0 or ix >= gnx:
                        break
                else:
                    iy += step_y
                    nxt_y += du_y
                    if iy < 0 or iy >= gny:
                        break
            rest_top[n_path] = -1.0
            for q in range(n_path - 1, -1, -1):
                rest_top[q] = max(rest_top[q + 1], cell_max_height[path[q]])
            # Pass 2: offer each cell to the rays low enough to meet it, bottom row first; rows
            # [0, low) are all that may still be active.
            low = H
            u_enter = u0
            for q in range(n_path):
                if low == 0:
                    break
                c = path[q]
                u_exit = u_out[q]
                cell_top = cell_max_height[c]
                for i in range(low - 1, -1, -1):
                    za = oz + slope[i] * u_enter
                    zb = oz + slope[i] * u_exit
                    if min(za, zb) > cell_top:
                        break  # and every row above passes above the cell too
                    if done[i]:
                        continue
                    if q > 0 and (best[i] <= u_enter * secant[i]
                                  or (slope[i] >= 0.0 and za > rest_top[q])):
                        done[i] = True
                        continue
                    inv = 1.0 / secant[i]
                    b, cl, pr, nx, ny, nz = hit_cell(
                        c, ox, oy, oz, hx * inv, hy * inv, slope[i] * inv, best[i], cls[i],
                        prim[i], normal[i, 0], normal[i, 1], normal[i, 2], ptype, params, kind,
                        cell_start, cell_items)
                    best[i] = b
                    cls[i] = cl
                    prim[i] = pr
                    normal[i, 0] = nx
                    normal[i, 1] = ny
                    normal[i, 2] = nz
                while low > 0 and done[low - 1]:
                    low -= 1
                u_enter = u_exit
            mx = markers[n, 0]
            my = markers[n, 1]
            mz = markers[n, 2]
            mr = markers[n, 3]
            for i in range(H):
                inv = 1.0 / secant[i]
                dx = hx * inv
                dy = hy * inv
                dz = slope[i] * inv
                t, cl, pr, nx, ny, nz = beacon_and_marker(
                    ox, oy, oz, dx, dy, dz, best[i], cls[i], prim[i], normal[i, 0], normal[i, 1],
                    normal[i, 2], dest[s, 0], dest[s, 1], dest[s, 2], dest[s, 3], beacon_angle, mx,
                    my, mz, mr)
                write_pixel(mode, out_u8, out_depth, n, i, j, t, cl, pr, ox, oy, dx, dy, dz, nx, ny,
                            nz, tint, bounds[s, 0], bounds[s, 1], t_max)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def bounds_level(size, pos, cos_yaw, sin_yaw, c, h, length, slope, secant, far):
    """:meth:`uavdqn.render.camera.Renderer.bounds_depth`'s distances, (N, H, W): each level
    column's horizontal ray to the map's edge walls, each pixel's ray to the ceiling. The same
    operations in the same order as the NumPy expressions it replaced, without fastmath, so the
    same floats (``tests/test_geometry.py``)."""
    n, rows, cols = pos.shape[0], slope.shape[0], c.shape[0]
    out = np.empty((n, rows, cols))
    for i in range(n):
        headroom = max(size[i, 2] - pos[i, 2], 0.0)
        for w in range(cols):
            hx = (c[w] * cos_yaw[i] + h[w] * sin_yaw[i]) / length[w]
            hy = (c[w] * sin_yaw[i] - h[w] * cos_yaw[i]) / length[w]
            ux = (size[i, 0] - pos[i, 0]) / hx if hx > 0 else (-pos[i, 0] / hx if hx < 0
                                                               else np.inf)
            uy = (size[i, 1] - pos[i, 1]) / hy if hy > 0 else (-pos[i, 1] / hy if hy < 0
                                                               else np.inf)
            edge = max(min(ux, uy), 0.0)
            for r in range(rows):
                s = slope[r, w]
                u = min(edge, headroom / s if s > 0 else np.inf)
                out[i, r, w] = min(u * secant[r, w], far)
    return out
