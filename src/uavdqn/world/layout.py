"""The block-and-street layout's random draws, in one Numba kernel.

:func:`uavdqn.world.generator.generate_city` lays a city of blocks out from one NumPy
generator: the blocks along each axis, then per block a park of trees or lots of buildings,
then the street trees, several hundred draws in all. :func:`block_layout` makes those draws
in the same order from the same generator and returns the buildings and trees as arrays;
the generator rounds them and builds the objects. Numba's ``Generator`` methods compute
NumPy's doubles from the same bit generator, so a seed lays out the city it laid out when
this loop was Python (``tests/data/city_digests.json`` records the cities' digests). The wall
layout stays Python in the generator: it is a few draws.

Columns of the arrays returned:

- buildings: centre x, centre y, width, depth (each rounded to the centimetre as NumPy
  rounds), height (not rounded: the generator rounds it to the decimetre);
- trees: x, y, crown radius, trunk height, trunk radius, and the cone's height as a multiple
  of its radius (NaN for a spherical crown), none rounded.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True, nogil=True)
def _spans(rng, extent: float, block_min: float, block_max: float, street: float
           ) -> list:
    """Block intervals along one axis, separated by streets, with a street at each edge."""
    spans = []
    x = street * 0.75
    end = extent - street * 0.75
    while x + block_min <= end:
        w = min(rng.uniform(block_min, block_max), end - x)
        spans.append((x, x + w))
        x += w + street
    return spans


@nb.njit(cache=True, nogil=True)
def draw_tree(rng, x: float, y: float, crown: np.ndarray, trunk: np.ndarray,
              cone_fraction: float, max_radius: float
              ) -> tuple[float, float, float, float, float, float]:
    """Draw one tree at (x, y): its row of the tree columns (crown radius, trunk height and
    radius, crown shape). The wall layout, which stays Python, draws its trees with it too."""
    radius = min(rng.uniform(crown[0], crown[1]), max_radius)
    trunk_h = rng.uniform(trunk[0], trunk[1])
    trunk_r = rng.uniform(0.15, 0.35)
    cone = rng.uniform(2.5, 4.0) if rng.random() < cone_fraction else math.nan
    return (x, y, radius, trunk_h, trunk_r, cone)


@nb.njit(cache=True, nogil=True)
def _linspace(start: float, stop: float, num: int) -> np.ndarray:
    """``np.linspace(start, stop, num)``, the same doubles (NumPy: ``i * step + start``, the
    last point exactly ``stop``)."""
    out = np.empty(num)
    step = (stop - start) / (num - 1)
    for i in range(num):
        out[i] = i * step + start
    out[num - 1] = stop
    return out


@nb.njit(cache=True, nogil=True)
def _rounded(value: float) -> float:
    """To the centimetre as NumPy rounds a float (scale, round half to even, unscale)."""
    return np.rint(value * 100.0) / 100.0


@nb.njit(cache=True, nogil=True)
def block_layout(rng, size: np.ndarray, block: np.ndarray, street: float, max_lots: int,
                 park_fraction: float, empty_lot: float, height_cdf: np.ndarray,
                 heights: np.ndarray, park_tree_spacing: float, crown: np.ndarray,
                 trunk: np.ndarray, cone_fraction: float, street_tree_spacing: float,
                 street_tree_prob: float) -> tuple[np.ndarray, np.ndarray]:
    """Buildings (n, 5) and trees (m, 6) of one block layout drawn from ``rng`` (a NumPy
    ``Generator``, advanced as the draws consume it); columns in the module docstring.

    ``height_cdf`` is the normalised cumulative sum of the (low, mid, tower) mix, as
    ``Generator.choice`` computes it from ``p``; ``heights`` the (3, 2) height ranges.
    The other arguments are the :class:`~uavdqn.world.generator.CitySpec` fields of the
    same names (``size``: x, y extent and ceiling; ``block``, ``crown``, ``trunk``: ranges).
    """
    sx, sy, sz = size[0], size[1], size[2]
    xs = _spans(rng, sx, block[0], block[1], street)
    ys = _spans(rng, sy, block[0], block[1], street)
    buildings = [(0.0, 0.0, 0.0, 0.0, 0.0)][:0]
    trees = [(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)][:0]
    r_max = crown[1]
    for x0, x1 in xs:
        for y0, y1 in ys:
            if rng.random() < park_fraction:  # a park: trees kept apart by the spacing
                n_target = int((x1 - x0) * (y1 - y0) / (park_tree_spacing ** 2 * 2.5))
                placed = [(0.0, 0.0)][:0]
                for _ in range(n_target * 4):
                    if len(placed) >= n_target:
                        break
                    x = rng.uniform(x0 + r_max, x1 - r_max)
                    y = rng.uniform(y0 + r_max, y1 - r_max)
                    free = True
                    for a, b in placed:
                        if math.hypot(x - a, y - b) < park_tree_spacing:
                            free = False
                            break
                    if free:
                        placed.append((x, y))
                        trees.append(draw_tree(rng, x, y, crown, trunk, cone_fraction, r_max))
                continue
            nlx = rng.integers(1, max_lots + 1)
            nly = rng.integers(1, max_lots + 1)
            ex = _linspace(x0, x1, nlx + 1)
            ey = _linspace(y0, y1, nly + 1)
            for i in range(nlx):
                for j in range(nly):
                    if rng.random() < empty_lot:
                        continue
                    setback = rng.uniform(0.5, 2.0)
                    w = ex[i + 1] - ex[i] - 2 * setback
                    d = ey[j + 1] - ey[j] - 2 * setback
                    if w < 3 or d < 3:
                        continue
                    u = rng.random()  # Generator.choice(3, p=mix): one double, searched
                    cls = 0
                    while cls < 2 and height_cdf[cls] <= u:
                        cls += 1
                    height = min(rng.uniform(heights[cls, 0], heights[cls, 1]), sz - 2.0)
                    buildings.append((_rounded((ex[i] + ex[i + 1]) / 2),
                                      _rounded((ey[j] + ey[j + 1]) / 2),
                                      _rounded(w), _rounded(d), height))
    if street_tree_spacing > 0:
        offset = 1.6
        max_radius = max(1.0, street / 2 - offset - 1.5)
        reach = crown[1] + 0.2
        for x0, x1 in xs:
            for y0, y1 in ys:
                edges = ((x0, y0 - offset, x1, y0 - offset), (x0, y1 + offset, x1, y1 + offset),
                         (x0 - offset, y0, x0 - offset, y1), (x1 + offset, y0, x1 + offset, y1))
                for ax, ay, bx, by in edges:
                    n = int(math.hypot(bx - ax, by - ay) // street_tree_spacing)
                    for k in range(n):
                        if rng.random() >= street_tree_prob:
                            continue
                        f = (k + 0.5) / n
                        x, y = ax + f * (bx - ax), ay + f * (by - ay)
                        if reach < x < sx - reach and reach < y < sy - reach:
                            trees.append(draw_tree(rng, x, y, crown, trunk, cone_fraction,
                                                   max_radius))
    out_b = np.empty((len(buildings), 5))
    for i, row in enumerate(buildings):
        for c in range(5):
            out_b[i, c] = row[c]
    out_t = np.empty((len(trees), 6))
    for i, row in enumerate(trees):
        for c in range(6):
            out_t[i, c] = row[c]
    return out_b, out_t
