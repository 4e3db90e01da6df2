"""A 3D occupancy grid of a city, inflated for a spherical UAV.

Voxel (i, j, k) has its centre at ((i + 0.5) r, (j + 0.5) r, (k + 0.5) r) for resolution r. A
voxel is blocked when its centre is closer than ``inflate + r * sqrt(3) / 2`` to any obstacle,
the ground, the ceiling or the map boundary. The extra half-diagonal makes the grid
conservative: every point of a straight move between two neighbouring free voxel centres (26
neighbours) is then at least ``inflate`` from every obstacle, so a grid path is a flyable path
for a UAV of radius ``inflate``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from uavdqn.world.city import City
from uavdqn.world.geometry import BOX, city_primitives, distance_to_primitive, primitive_aabbs


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _mark_blocked(blocked, res, margin, ptype, params, aabb):
    """Block the voxels whose centre is nearer than ``margin`` to a primitive.

    A box's distance needs no evaluation per voxel within its own height span: there it is
    the column's distance to the footprint outside the footprint, and negative inside. So a
    column whose distance to the footprint is ``margin`` or more is skipped (nothing above
    or below the box is nearer), and the rest evaluate only the voxels above and below the
    box; the same comparisons decide, so the same voxels are blocked."""
    nx, ny, nz = blocked.shape
    for i in range(ptype.shape[0]):
        i0 = max(0, math.floor((aabb[i, 0] - margin) / res - 0.5))
        i1 = min(nx - 1, math.ceil((aabb[i, 3] + margin) / res - 0.5))
        j0 = max(0, math.floor((aabb[i, 1] - margin) / res - 0.5))
        j1 = min(ny - 1, math.ceil((aabb[i, 4] + margin) / res - 0.5))
        k0 = max(0, math.floor((aabb[i, 2] - margin) / res - 0.5))
        k1 = min(nz - 1, math.ceil((aabb[i, 5] + margin) / res - 0.5))
        box = ptype[i] == BOX
        # distance_to_primitive's box terms: centre and half extents
        cx = 0.5 * (params[i, 0] + params[i, 3])
        cy = 0.5 * (params[i, 1] + params[i, 4])
        cz = 0.5 * (params[i, 2] + params[i, 5])
        hx = 0.5 * (params[i, 3] - params[i, 0])
        hy = 0.5 * (params[i, 4] - params[i, 1])
        hz = 0.5 * (params[i, 5] - params[i, 2])
        for a in range(i0, i1 + 1):
            x = (a + 0.5) * res
            for b in range(j0, j1 + 1):
                y = (b + 0.5) * res
                if box:
                    ox = max(abs(x - cx) - hx, 0.0)
                    oy = max(abs(y - cy) - hy, 0.0)
                    if (ox > 0.0 or oy > 0.0) and math.sqrt(ox * ox + oy * oy) >= margin:
                        continue
                for c in range(k0, k1 + 1):
                    if blocked[a, b, c]:
                        continue
                    z = (c + 0.5) * res
                    if ((box and abs(z - cz) - hz <= 0.0)
                            or distance_to_primitive(ptype, params, i, x, y, z) < margin):
                        blocked[a, b, c] = True


#: The largest planner grid (cells) built: a larger one would take gigabytes and minutes.
MAX_CELLS = 60_000_000


@dataclass
class OccupancyGrid:
    """Blocked voxels of a city for a UAV of radius ``inflate``.

    Attributes:
        blocked: (nx, ny, nz) bool array.
        resolution: voxel edge length in metres.
        inflate: the UAV radius (plus any safety margin) the grid was inflated by.
    """

    blocked: np.ndarray
    resolution: float
    inflate: float

    @classmethod
    def from_city(cls, city: City, resolution: float = 2.0, inflate: float = 0.5) -> OccupancyGrid:
        """Voxelise ``city`` at ``resolution`` metres for a UAV of radius ``inflate``."""
        if not (resolution > 0 and math.isfinite(resolution)):
            raise ValueError(f"resolution must be a positive number of metres, got {resolution!r}")
        if not (inflate >= 0 and math.isfinite(inflate)):
            raise ValueError(f"inflate must be >= 0 metres, got {inflate!r}")
        return city.derived(("occupancy", resolution, inflate),
                            lambda: cls._build(city, resolution, inflate), route=False)

    @classmethod
    def _build(cls, city: City, resolution: float, inflate: float) -> OccupancyGrid:
        sx, sy, sz = city.size
        shape = (max(1, int(sx // resolution)), max(1, int(sy // resolution)),
                 max(1, int(sz // resolution)))
        cells = shape[0] * shape[1] * shape[2]
        if cells > MAX_CELLS:
            raise ValueError(f"city {city.name!r} ({sx:g} x {sy:g} x {sz:g} m) needs a planner "
                             f"grid of {cells:,} cells at {resolution:g} m, over the "
                             f"{MAX_CELLS:,} it allows; use a smaller city or a lower ceiling")
        margin = inflate + resolution * math.sqrt(3.0) / 2.0
        centres = [(np.arange(n) + 0.5) * resolution for n in shape]
        bx = (centres[0] < margin) | (centres[0] > sx - margin)
        by = (centres[1] < margin) | (centres[1] > sy - margin)
        bz = (centres[2] < margin) | (centres[2] > sz - margin)
        blocked = np.zeros(shape, dtype=bool)  # the border, slab by slab: no temporaries
        blocked[bx] = True
        blocked[:, by] = True
        blocked[:, :, bz] = True
        ptype, params, _, _ = city_primitives(city)
        if len(ptype):
            _mark_blocked(blocked, float(resolution), float(margin), ptype, params,
                          primitive_aabbs(ptype, params))
        return cls(blocked=blocked, resolution=float(resolution), inflate=float(inflate))

    @property
    def shape(self) -> tuple[int, int, int]:
        """(nx, ny, nz)."""
        return self.blocked.shape  # type: ignore[return-value]

    def centre(self, index) -> np.ndarray:
        """Centre (x, y, z) of the voxel with integer index (i, j, k) (or an (M, 3) array)."""
        return (np.asarray(index, dtype=np.float64) + 0.5) * self.resolution

    def index_of(self, point) -> np.ndarray:
        """Integer voxel index (i, j, k) containing ``point``, clipped into the grid."""
        idx = np.floor(np.asarray(point, dtype=np.float64) / self.resolution).astype(np.int64)
        return np.clip(idx, 0, np.array(self.shape) - 1)
