"""Cities shipped with the package and the names users pick them by.

``paper`` is a fixed 200 m x 200 m city in the spirit of the paper's urban map (dense
buildings and trees of different heights, the start and destination at opposite corners with
obstacles between them). ``tiny`` is a 40 m x 40 m city with one building between the start and
the destination, for tests and smoke runs. Both are JSON files under ``world/data``; the paper
city was made once by ``scripts/make_presets.py`` with the generator and is kept as a file so it
never changes under users' feet. ``helsinki`` is central Helsinki imported from OpenStreetMap
(polygon footprints; ``scripts/make_helsinki.py``, map data (c) OpenStreetMap contributors,
ODbL). ``easy``, ``medium`` and ``hard`` are random-city difficulties
(see :data:`uavdqn.world.generator.DIFFICULTIES`).
"""

from __future__ import annotations

from pathlib import Path

from uavdqn.world.city import FIXED_CITIES, City
from uavdqn.world.generator import DIFFICULTIES, MIXED, generate_city

#: Every preset name: the fixed cities and the random-city difficulties.
PRESETS = (*FIXED_CITIES, *DIFFICULTIES, MIXED)


def load_preset(name: str) -> City:
    """Load a fixed city shipped with the package (``paper``, ``tiny`` or ``helsinki``)."""
    if name not in FIXED_CITIES:
        hint = (" (a random-city difficulty: use generate_city(name, seed))"
                if name in DIFFICULTIES else "")
        raise ValueError(f"unknown city preset {name!r}{hint}; fixed cities are {FIXED_CITIES}")
    return City.preset(name)


def resolve_city(city: City | str, seed: int | None = None) -> City:
    """A city from a :class:`City`, a fixed preset name, a difficulty name, or a file path."""
    if isinstance(city, City):
        return city
    if not isinstance(city, str):
        raise TypeError(f"city must be a City, a preset name or a path, got {type(city).__name__}")
    if city in FIXED_CITIES:
        return load_preset(city)
    if city in DIFFICULTIES or city == MIXED:
        return generate_city(city, seed=seed)
    path = Path(city)
    if not path.exists():
        raise ValueError(f"city {city!r} is neither a preset {PRESETS} nor an existing file")
    return City.load(path)
