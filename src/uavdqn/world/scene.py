"""A city compiled for the kernels: flat primitive arrays and a 2D uniform grid.

The simulator and the renderer work on a :class:`SceneBatch`: the primitives of one or more
cities concatenated, each city with its own uniform x/y grid whose cells list the primitives
that overlap them (CSR arrays) and the tallest point in the cell. A ray walks the grid cell by
cell (DDA) and tests only the few primitives of each cell; a cell lower than the ray is skipped.

A batch of several cities lets one render call serve N UAVs that each fly a different random
city (``uavdqn/RandomCity-v0``); in ``uavdqn/PaperCity-v0`` all UAVs share scene 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numba as nb
import numpy as np

from uavdqn.world.city import City
from uavdqn.world.geometry import city_primitives, primitive_aabbs

#: Default grid cell size in metres (benchmarks/render.py: 6 m is within 10% of the best of
#: 3-10 m on the paper, medium and hard cities).
DEFAULT_CELL_SIZE = 6.0


@dataclass
class SceneBatch:
    """K compiled cities, concatenated. All arrays are C-contiguous NumPy arrays.

    Attributes:
        ptype, params, kind, owner, aabb, tint: per primitive (P rows): type code, six
            parameters, kind code, index of the building/tree it belongs to, bounds, and a
            brightness factor for rendering.
        prim_start: (K + 1,) the primitives of scene k are ``prim_start[k]:prim_start[k+1]``.
        bounds: (K, 3) map size (x, y, ceiling). dest: (K, 4) destination x, y, z, radius.
        max_height: (K,) tallest obstacle point of each scene.
        grid_cell: (K,) cell size; grid_n: (K, 2) cells along x and y;
        cell_offset: (K + 1,) first cell of each scene in the cell arrays.
        cell_start: (C + 1,) CSR offsets into ``cell_items``; cell_items: primitive indices;
        cell_max_height: (C,) tallest point of what overlaps each cell.
    """

    ptype: np.ndarray
    params: np.ndarray
    kind: np.ndarray
    owner: np.ndarray
    aabb: np.ndarray
    tint: np.ndarray
    prim_start: np.ndarray
    bounds: np.ndarray
    dest: np.ndarray
    max_height: np.ndarray
    grid_cell: np.ndarray
    grid_n: np.ndarray
    cell_offset: np.ndarray
    cell_start: np.ndarray
    cell_items: np.ndarray
    cell_max_height: np.ndarray

    @property
    def num_scenes(self) -> int:
        """Number of cities in the batch."""
        return len(self.bounds)

    @classmethod
    def from_city(cls, city: City, cell_size: float = DEFAULT_CELL_SIZE) -> SceneBatch:
        """Compile one city (kept with it; the obstacles are compiled once for all routes)."""
        d = city.destination
        return city.derived(("scene", cell_size), lambda: replace(
            city.derived(("scene", cell_size), lambda: _compile(city, cell_size), route=False),
            dest=np.array([[*d.position, d.radius]], dtype=np.float64)))

    @classmethod
    def from_cities(cls, cities: Sequence[City],
                    cell_size: float = DEFAULT_CELL_SIZE) -> SceneBatch:
        """Compile and concatenate several cities; scene k is ``cities[k]``."""
        return cls.concatenate([cls.from_city(c, cell_size) for c in cities])

    @classmethod
    def concatenate(cls, scenes: Sequence[SceneBatch]) -> SceneBatch:
        """Join batches into one, re-basing primitive and cell indices."""
        if len(scenes) == 1:
            return scenes[0]
        prim_counts = [len(s.ptype) for s in scenes]
        prim_base = np.concatenate([[0], np.cumsum(prim_counts)])
        cell_counts = [len(s.cell_max_height) for s in scenes]
        cell_base = np.concatenate([[0], np.cumsum(cell_counts)])
        item_counts = [len(s.cell_items) for s in scenes]
        item_base = np.concatenate([[0], np.cumsum(item_counts)])
        prim_start = [np.zeros(1, np.int64)]
        cell_offset = [np.zeros(1, np.int64)]
        cell_start = [np.zeros(1, np.int64)]
        for i, s in enumerate(scenes):
            prim_start.append(s.prim_start[1:] + prim_base[i])
            cell_offset.append(s.cell_offset[1:] + cell_base[i])
            cell_start.append(s.cell_start[1:] + item_base[i])
        return cls(
            ptype=np.concatenate([s.ptype for s in scenes]),
            params=np.concatenate([s.params for s in scenes]),
            kind=np.concatenate([s.kind for s in scenes]),
            owner=np.concatenate([s.owner for s in scenes]),
            aabb=np.concatenate([s.aabb for s in scenes]),
            tint=np.concatenate([s.tint for s in scenes]),
            prim_start=np.concatenate(prim_start),
            bounds=np.concatenate([s.bounds for s in scenes]),
            dest=np.concatenate([s.dest for s in scenes]),
            max_height=np.concatenate([s.max_height for s in scenes]),
            grid_cell=np.concatenate([s.grid_cell for s in scenes]),
            grid_n=np.concatenate([s.grid_n for s in scenes]),
            cell_offset=np.concatenate(cell_offset),
            cell_start=np.concatenate(cell_start),
            cell_items=np.concatenate(
                [s.cell_items + prim_base[i] for i, s in enumerate(scenes)]),
            cell_max_height=np.concatenate([s.cell_max_height for s in scenes]),
        )


#: The arrays of a :class:`SceneBatch` by what their rows are: one per primitive, per scene,
#: per grid cell, per cell item; and the offset arrays (one row more than their scenes/cells).
_PER_PRIM = ("ptype", "params", "kind", "owner", "aabb", "tint")
_PER_SCENE = ("bounds", "dest", "max_height", "grid_cell", "grid_n")
_PER_CELL = ("cell_max_height",)


class SceneArena:
    """One batch for the cities a vector env's slots fly, updated as the slots change city.

    :meth:`SceneBatch.concatenate` copies every scene anew; a random-city env changes a few of
    its 64 cities a step. The arena keeps room beyond the scenes in use and appends a new city's
    scene there, so a step copies only what changed; the scenes of cities no longer flown stay
    where they are, unused, until the room runs out and the arena is rebuilt from the cities in
    use, with room for as many again. Each scene's arrays are those of its city's own compiled
    scene, re-based as :meth:`SceneBatch.concatenate` re-bases them, so a UAV renders and
    collides exactly as in a batch concatenated anew (``tests/test_scene.py``).
    """

    def __init__(self, cell_size: float = DEFAULT_CELL_SIZE) -> None:
        self.cell_size = cell_size
        self._room: dict[str, np.ndarray] = {}
        self._used = (0, 0, 0, 0)  # scenes, primitives, cells, cell items
        self._held: dict[int, tuple[City, int]] = {}  # id(city) -> (city, its scene)
        self.batch: SceneBatch | None = None

    def place(self, cities: Sequence[City]) -> np.ndarray:
        """Make :attr:`batch` hold every city of ``cities``; returns each one's scene index."""
        held: dict[int, tuple[City, int]] = {}
        new: list[tuple[City, SceneBatch]] = []
        for c in cities:
            if id(c) in held:
                continue
            entry = self._held.get(id(c))  # held cities are alive: their ids are their own
            if entry is None:
                new.append((c, SceneBatch.from_city(c, self.cell_size)))
                entry = (c, -1)
            held[id(c)] = entry
        if new and not self._fits([sc for _, sc in new]):  # start again from the cities in use
            new = [(c, SceneBatch.from_city(c, self.cell_size)) for c, _ in held.values()]
            self._make_room([sc for _, sc in new])
        for c, sc in new:
            held[id(c)] = (c, self._append(sc))
        self._held = held
        if new or self.batch is None:
            k, p, n, i = self._used
            r = self._room
            self.batch = SceneBatch(
                **{f: r[f][:p] for f in _PER_PRIM}, **{f: r[f][:k] for f in _PER_SCENE},
                **{f: r[f][:n] for f in _PER_CELL}, prim_start=r["prim_start"][:k + 1],
                cell_offset=r["cell_offset"][:k + 1], cell_start=r["cell_start"][:n + 1],
                cell_items=r["cell_items"][:i])
        return np.array([held[id(c)][1] for c in cities], dtype=np.int64)

    def _fits(self, scenes: list[SceneBatch]) -> bool:
        if not self._room:
            return False
        k, p, n, i = self._used
        return (k + len(scenes) <= len(self._room["bounds"])
                and p + sum(len(s.ptype) for s in scenes) <= len(self._room["ptype"])
                and n + sum(len(s.cell_max_height) for s in scenes)
                <= len(self._room["cell_max_height"])
                and i + sum(len(s.cell_items) for s in scenes) <= len(self._room["cell_items"]))

    def _make_room(self, scenes: list[SceneBatch]) -> None:
        """Empty room for twice as much as ``scenes`` (the cities in use, appended next)."""
        k, p = len(scenes), sum(len(s.ptype) for s in scenes)
        n = sum(len(s.cell_max_height) for s in scenes)
        i = sum(len(s.cell_items) for s in scenes)
        rows = {**dict.fromkeys(_PER_PRIM, p), **dict.fromkeys(_PER_SCENE, k),
                **dict.fromkeys(_PER_CELL, n), "cell_items": i, "prim_start": k + 1,
                "cell_offset": k + 1, "cell_start": n + 1}
        self._room = {f: np.zeros((2 * m + 1, *getattr(scenes[0], f).shape[1:]),
                                  dtype=getattr(scenes[0], f).dtype) for f, m in rows.items()}
        self._used = (0, 0, 0, 0)

    def _append(self, sc: SceneBatch) -> int:
        """Copy the one-city scene ``sc`` into the room, re-based as
        :meth:`SceneBatch.concatenate` re-bases it; returns its scene index."""
        k, p, n, i = self._used
        r = self._room
        dp, dn, di = len(sc.ptype), len(sc.cell_max_height), len(sc.cell_items)
        for f in _PER_PRIM:
            r[f][p:p + dp] = getattr(sc, f)
        for f in _PER_SCENE:
            r[f][k] = getattr(sc, f)[0]
        r["cell_max_height"][n:n + dn] = sc.cell_max_height
        r["prim_start"][k + 1] = p + dp
        r["cell_offset"][k + 1] = n + dn
        r["cell_start"][n + 1:n + dn + 1] = sc.cell_start[1:] + i
        r["cell_items"][i:i + di] = sc.cell_items + p
        self._used = (k + 1, p + dp, n + dn, i + di)
        return k


def _compile(city: City, cell_size: float) -> SceneBatch:
    if not (cell_size > 0 and math.isfinite(cell_size)):
        raise ValueError(f"cell_size must be a positive number of metres, got {cell_size!r}")
    ptype, params, kind, owner = city_primitives(city)
    aabb = primitive_aabbs(ptype, params)
    sx, sy, sz = city.size
    nx = max(1, math.ceil(sx / cell_size))
    ny = max(1, math.ceil(sy / cell_size))
    cell_start, items, cell_max = _cell_lists(aabb, cell_size, nx, ny)
    # A stable, per-object brightness variation so neighbouring buildings are told apart.
    tint = 0.82 + 0.36 * ((owner * 0.6180339887 + kind * 0.37) % 1.0)
    return SceneBatch(
        ptype=ptype,
        params=np.ascontiguousarray(params),
        kind=kind,
        owner=owner,
        aabb=aabb,
        tint=tint.astype(np.float64),
        prim_start=np.array([0, len(ptype)], dtype=np.int64),
        bounds=np.array([[sx, sy, sz]], dtype=np.float64),
        dest=np.zeros((1, 4)),  # the route's: SceneBatch.from_city sets it
        max_height=np.array([aabb[:, 5].max() if len(ptype) else 0.0]),
        grid_cell=np.array([cell_size], dtype=np.float64),
        grid_n=np.array([[nx, ny]], dtype=np.int64),
        cell_offset=np.array([0, nx * ny], dtype=np.int64),
        cell_start=cell_start,
        cell_items=items,
        cell_max_height=cell_max,
    )



@nb.njit(cache=True, nogil=True)
def _cells_of(box: np.ndarray, cell_size: float, nx: int, ny: int) -> tuple[int, int, int, int]:
    """The grid cells (i0, i1, j0, j1, inclusive) that one primitive's bounds overlap."""
    return (max(0, math.floor(box[0] / cell_size)), min(nx - 1, math.floor(box[3] / cell_size)),
            max(0, math.floor(box[1] / cell_size)), min(ny - 1, math.floor(box[4] / cell_size)))


@nb.njit(cache=True, nogil=True)
def _cell_lists(aabb: np.ndarray, cell_size: float, nx: int, ny: int
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The grid's CSR lists for the primitives' bounds ``aabb``: (cell_start (C + 1,),
    cell_items, cell_max_height (C,)), each cell's items in primitive order."""
    counts = np.zeros(nx * ny, np.int64)
    cell_max = np.zeros(nx * ny)
    for i in range(aabb.shape[0]):
        i0, i1, j0, j1 = _cells_of(aabb[i], cell_size, nx, ny)
        for ix in range(i0, i1 + 1):
            for iy in range(j0, j1 + 1):
                counts[iy * nx + ix] += 1
                cell_max[iy * nx + ix] = max(cell_max[iy * nx + ix], aabb[i, 5])
    cell_start = np.zeros(nx * ny + 1, np.int64)
    cell_start[1:] = np.cumsum(counts)
    items = np.empty(cell_start[-1], np.int64)
    fill = cell_start[:-1].copy()
    for i in range(aabb.shape[0]):
        i0, i1, j0, j1 = _cells_of(aabb[i], cell_size, nx, ny)
        for ix in range(i0, i1 + 1):
            for iy in range(j0, j1 + 1):
                items[fill[iy * nx + ix]] = i
                fill[iy * nx + ix] += 1
    return cell_start, items, cell_max
