"""The city: data and geometry (the paper's 3D urban map). Imports nothing above it.

- :mod:`~uavdqn.world.city`: the :class:`City` model and the ``uavdqn.city/1`` file format.
- :mod:`~uavdqn.world.generator`: seeded procedural cities and difficulty presets.
- :mod:`~uavdqn.world.presets`: the shipped ``paper`` and ``tiny`` cities.
- :mod:`~uavdqn.world.geometry`: exact distance and ray queries for the solids (Numba).
- :mod:`~uavdqn.world.sweep`: continuous collision checking of a moving sphere.
- :mod:`~uavdqn.world.scene`: a city compiled into flat arrays and a 2D grid for the kernels.
- :mod:`~uavdqn.world.occupancy` and :mod:`~uavdqn.world.planner`: the inflated voxel grid,
  A*/Dijkstra and :func:`shortest_path`.
"""

from uavdqn.world.city import (
    Building,
    City,
    CityFormatError,
    Crown,
    Destination,
    Pose,
    Tree,
)
from uavdqn.world.generator import DIFFICULTIES, CitySpec, generate_city
from uavdqn.world.occupancy import OccupancyGrid
from uavdqn.world.planner import CostToGo, PlannedPath, cost_to_go, shortest_path
from uavdqn.world.presets import FIXED_CITIES, PRESETS, load_preset, resolve_city
from uavdqn.world.scene import SceneBatch

__all__ = [
    "DIFFICULTIES",
    "FIXED_CITIES",
    "PRESETS",
    "Building",
    "City",
    "CityFormatError",
    "CitySpec",
    "CostToGo",
    "Crown",
    "Destination",
    "OccupancyGrid",
    "PlannedPath",
    "Pose",
    "SceneBatch",
    "Tree",
    "cost_to_go",
    "generate_city",
    "load_preset",
    "resolve_city",
    "shortest_path",
]
