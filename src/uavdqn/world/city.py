"""The city model and its file format, ``uavdqn.city/2`` (``/1`` files read unchanged).

A :class:`City` is plain data: the map size (x extent, y extent, ceiling), buildings standing
on the ground (axis-aligned boxes, or prisms over polygon footprints), trees (a trunk cylinder
and a sphere or cone crown), the start pose and the destination. z is up, lengths are
metres, x and y run from 0 to the size.

Everything that reads a city from outside (a file, a dict) goes through :meth:`City.from_dict`,
which checks every field and raises :class:`CityFormatError` naming the field and the fix, so a
bad file never reaches the compiled kernels. :meth:`City.save` writes atomically.

Example:
    >>> from uavdqn import City
    >>> city = City.preset("tiny")
    >>> city.to_dict()["format"]
    'uavdqn.city/1'
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from uavdqn.errors import UserError
from uavdqn.fileio import atomic_write_text
from uavdqn.world.polygon import bounding_box, check_footprint

T = TypeVar("T")

#: The format this version writes for a city with polygon footprints; it reads both.
FORMAT = "uavdqn.city/2"
#: The format of 0.1 and 0.2: boxes only. A city without polygons is still written as /1, so
#: that older readers load it.
FORMAT_1 = "uavdqn.city/1"
_FORMATS = (FORMAT_1, FORMAT)
_TOP_LEVEL_KEYS = {"format", "name", "size", "buildings", "trees", "start", "destination",
                   "attribution"}
_CROWN_SHAPES = ("sphere", "cone")


class CityFormatError(UserError, ValueError):
    """A city file or dict is not a valid ``uavdqn.city/1`` or ``/2`` document.

    The message names the offending field (for example ``buildings[3].height``) and says what
    is wrong and how to fix it.
    """


@dataclass(frozen=True)
class Building:
    """A building standing on the ground: an axis-aligned box, or a prism over a polygon.

    Attributes:
        center: (x, y) of the footprint's bounding-box centre in metres.
        size: (x, y) extent of the footprint's bounding box in metres.
        height: roof height above the ground in metres.
        footprint: None for a box; else the corners of a simple polygon, counter-clockwise
            (:func:`uavdqn.world.polygon.check_footprint`), and ``center``/``size`` are its
            bounding box. Build one with :meth:`from_footprint`.
    """

    center: tuple[float, float]
    size: tuple[float, float]
    height: float
    footprint: tuple[tuple[float, float], ...] | None = None

    @classmethod
    def from_footprint(cls, points: Sequence[Sequence[float]], height: float) -> Building:
        """A prism of ``height`` over a polygon (validated; raises ValueError naming the
        problem)."""
        pts = check_footprint([(p[0], p[1]) for p in points])
        x0, y0, x1, y1 = bounding_box(pts)
        return cls(center=((x0 + x1) / 2, (y0 + y1) / 2), size=(x1 - x0, y1 - y0),
                   height=float(height), footprint=tuple(pts))

    @property
    def bounds(self) -> tuple[float, float, float, float, float, float]:
        """(xmin, ymin, zmin, xmax, ymax, zmax) of the box, or of the prism's bounding box."""
        cx, cy = self.center
        hx, hy = self.size[0] / 2, self.size[1] / 2
        return (cx - hx, cy - hy, 0.0, cx + hx, cy + hy, self.height)

    @property
    def corners(self) -> tuple[tuple[float, float], ...]:
        """The footprint's corners counter-clockwise (a box's four corners, too)."""
        if self.footprint is not None:
            return self.footprint
        x0, y0, _, x1, y1, _ = self.bounds
        return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


@dataclass(frozen=True)
class Crown:
    """A tree crown: a sphere (``radius``, ``center_z``) or an upright cone (``radius`` at
    ``base_z``, apex at ``top_z``)."""

    shape: str
    radius: float
    center_z: float = 0.0
    base_z: float = 0.0
    top_z: float = 0.0

    @property
    def top(self) -> float:
        """Highest point of the crown in metres."""
        return self.center_z + self.radius if self.shape == "sphere" else self.top_z

    @property
    def bottom(self) -> float:
        """Lowest point of the crown in metres."""
        return self.center_z - self.radius if self.shape == "sphere" else self.base_z


@dataclass(frozen=True)
class Tree:
    """A tree: a vertical trunk cylinder from the ground plus a crown.

    Attributes:
        position: (x, y) of the trunk axis.
        trunk_radius: trunk radius in metres.
        trunk_height: trunk top above the ground in metres.
        crown: the crown shape.
    """

    position: tuple[float, float]
    trunk_radius: float
    trunk_height: float
    crown: Crown

    @property
    def height(self) -> float:
        """Highest point of the tree."""
        return max(self.trunk_height, self.crown.top)

    @property
    def footprint_radius(self) -> float:
        """Largest horizontal extent from the trunk axis."""
        return max(self.trunk_radius, self.crown.radius)


@dataclass(frozen=True)
class Pose:
    """Start pose: position (x, y, z) and heading in degrees (0 faces +x, counter-clockwise)."""

    position: tuple[float, float, float]
    yaw_deg: float = 0.0


@dataclass(frozen=True)
class Destination:
    """The destination: a sphere the UAV's centre must enter."""

    position: tuple[float, float, float]
    radius: float = 3.0


@dataclass(frozen=True)
class City:
    """A 3D urban map: size, buildings, trees, start pose and destination.

    Construct one with :meth:`from_dict`, :meth:`load`, :meth:`preset` or the procedural
    generator (:func:`uavdqn.world.generate_city`); all of them validate.
    """

    name: str
    size: tuple[float, float, float]
    buildings: tuple[Building, ...]
    trees: tuple[Tree, ...]
    start: Pose
    destination: Destination
    attribution: str | None = None
    """Where the map data come from and under which licence (an imported OpenStreetMap city
    records the ODbL's attribution here); None for generated and hand-made cities."""
    # What the kernels derive from the city, built once (see :meth:`derived`): values of the
    # route in ``_route_cache``; values of the obstacles alone in ``_geometry_cache``, one dict
    # that the cities :meth:`with_route` makes from this one share.
    _route_cache: dict = field(default_factory=dict, init=False, repr=False, compare=False,
                               hash=False)
    _geometry_cache: dict = field(default_factory=dict, init=False, repr=False, compare=False,
                                  hash=False)

    # ------------------------------------------------------------------ derived properties
    @property
    def ceiling(self) -> float:
        """Height of the ceiling (rising above it is a collision)."""
        return self.size[2]

    @property
    def start_to_destination(self) -> float:
        """Straight-line distance from the start to the destination centre, in metres."""
        return math.dist(self.start.position, self.destination.position)

    def derived(self, key: tuple, build: Callable[[], T], *, route: bool = True) -> T:
        """The value ``build()`` computes from this city, built on the first call and kept.

        This is the one place a city holds derived data (compiled primitives and scenes,
        occupancy grids, cost-to-go fields); a city is immutable, so they never go stale.
        ``route=False`` says the value depends on the size, buildings and trees only: the
        cities :meth:`with_route` makes from this one, which share them, build it once.
        """
        cache = self._route_cache if route else self._geometry_cache
        if key not in cache:
            cache[key] = build()
        return cache[key]

    def has_derived(self, key: tuple, *, route: bool = True) -> bool:
        """Whether :meth:`derived` already holds the value of ``key`` (nothing is built)."""
        return key in (self._route_cache if route else self._geometry_cache)

    @classmethod
    def _from_rows(cls, name: str, size: tuple[float, float, float], boxes: np.ndarray,
                   trees: np.ndarray, start: Pose, destination: Destination,
                   attribution: str | None = None) -> City:
        """A city of box buildings given as rows (centre x, centre y, size x, size y, height)
        and trees given as :func:`~uavdqn.world.geometry.tree_columns` rows: what the
        generator draws, made without a Python object per building and tree. The primitives
        are compiled from the arrays; the buildings and trees are built, equal value for value
        to the objects the rows describe, only when they are first read (an env never reads
        them). Not validated, so not for users: the generator's rows are a valid layout, and
        cities from files and dicts go through :meth:`from_dict`."""
        city = object.__new__(cls)
        city.__dict__.update(name=name, size=size, start=start, destination=destination,
                             attribution=attribution, _route_cache={}, _geometry_cache={},
                             _packed=(boxes, trees))
        return city

    def with_route(self, start: Pose, destination: Destination) -> City:
        """Return a copy with another start pose and destination (validated). The buildings
        and trees are this city's, already validated, and so is what was derived from them."""
        start, destination = _route({"start": _pose_to_dict(start),
                                     "destination": _destination_to_dict(destination)})
        packed = self.__dict__.get("_packed")
        if packed is None:
            city = City(name=self.name, size=self.size, buildings=self.buildings,
                        trees=self.trees, start=start, destination=destination,
                        attribution=self.attribution)
        else:  # (built from the same rows when read)
            city = City._from_rows(self.name, self.size, *packed, start, destination,
                                   self.attribution)
        object.__setattr__(city, "_geometry_cache", self._geometry_cache)
        _check_point_free(city, start.position, "start.position")
        _check_point_free(city, destination.position, "destination.position")
        return city

    def route_shared(self) -> dict[tuple, object]:
        """What the cities :meth:`with_route` makes from this one share with it, each under a
        name that is the same in any process holding an equal city: the buildings, the trees,
        the geometry cache, each value derived so far and what those values hold.

        A route drawn from this city in another process can travel without them and take this
        process's own on arrival (the ``city_workers`` of a fixed city's random routes)."""
        parts: dict[tuple, object] = {("buildings",): self.buildings, ("trees",): self.trees,
                                      ("geometry",): self._geometry_cache}
        for key, value in self._geometry_cache.items():
            parts[("value", key)] = value
            members = (enumerate(value) if isinstance(value, tuple)
                       else vars(value).items() if hasattr(value, "__dict__") else ())
            for name, member in members:
                if not isinstance(member, (int, float, str, tuple, type(None))):
                    # (the names are made of such values: they are never parts themselves)
                    parts[("value", key, name)] = member
        return parts

    def __getattr__(self, name: str) -> Any:
        # Only called where the usual lookup fails: a city that travelled packed
        # (:func:`packed_reduction`) builds its buildings and trees when first read.
        packed = self.__dict__.get("_packed") if name in ("buildings", "trees") else None
        if packed is None:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        buildings, trees = _unpack(*packed)
        object.__setattr__(self, "buildings", buildings)
        object.__setattr__(self, "trees", trees)
        self.__dict__.pop("_packed", None)
        return self.__dict__[name]

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict[str, Any]:
        """The city as a JSON-compatible dict: ``uavdqn.city/1`` when every building is a
        box, ``uavdqn.city/2`` when one has a polygon footprint."""
        polygons = any(b.footprint is not None for b in self.buildings)
        extra = {} if self.attribution is None else {"attribution": self.attribution}
        return {
            "format": FORMAT if polygons or extra else FORMAT_1,
            "name": self.name,
            **extra,
            "size": list(self.size),
            "buildings": [_building_to_dict(b) for b in self.buildings],
            "trees": [_tree_to_dict(t) for t in self.trees],
            "start": _pose_to_dict(self.start),
            "destination": _destination_to_dict(self.destination),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> City:
        """Build and validate a city from a ``uavdqn.city/1`` or ``/2`` dict.

        Raises:
            CityFormatError: a field is missing, of the wrong type, not finite, out of range,
                outside the map, or the start/destination is inside an obstacle.
        """
        if not isinstance(data, Mapping):
            raise CityFormatError(f"a city must be a JSON object, got {type(data).__name__}")
        fmt = data.get("format")
        unknown = sorted(set(data) - _TOP_LEVEL_KEYS)
        if unknown and fmt in _FORMATS:
            raise CityFormatError(f"unknown top-level key(s) {unknown}; a {fmt} city has "
                                  f"{sorted(_TOP_LEVEL_KEYS)} (a misspelling?)")
        if fmt not in _FORMATS:
            raise CityFormatError(
                f"format: expected one of {list(_FORMATS)}, got {fmt!r} (is this a uavdqn city "
                "file, or one written by a newer uavdqn?)"
            )
        name = data.get("name", "city")
        if not isinstance(name, str):
            raise CityFormatError(f"name: expected a string, got {type(name).__name__}")
        attribution = data.get("attribution")
        if attribution is not None and (fmt != FORMAT or not isinstance(attribution, str)):
            raise CityFormatError(f"attribution: a string in a {FORMAT!r} file, got "
                                  f"{type(attribution).__name__} in {fmt!r}")
        size = _vector(data, "size", "size", 3, positive=True)
        buildings = tuple(
            _building(b, f"buildings[{i}]", size, fmt)
            for i, b in enumerate(_list(data, "buildings"))
        )
        trees = tuple(_tree(t, f"trees[{i}]", size) for i, t in enumerate(_list(data, "trees")))
        start, dest = _route(data)
        city = cls(name=name, size=size, buildings=buildings, trees=trees, start=start,
                   destination=dest, attribution=attribution)
        _check_point_free(city, start.position, "start.position")
        _check_point_free(city, dest.position, "destination.position")
        return city

    def save(self, path: str | os.PathLike) -> Path:
        """Write the city as JSON, atomically (a temporary file, then a rename)."""
        path = Path(path)
        atomic_write_text(path, json.dumps(self.to_dict(), indent=1) + "\n")
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> City:
        """Read and validate a city file.

        Raises:
            FileNotFoundError: no such file.
            CityFormatError: the file is not valid JSON or not a valid city.
        """
        path = Path(path)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except UnicodeDecodeError as exc:
            raise CityFormatError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start}); "
                                  "a city file is UTF-8 JSON") from None
        except json.JSONDecodeError as exc:
            raise CityFormatError(f"{path}: not valid JSON ({exc})") from None
        try:
            return cls.from_dict(data)
        except CityFormatError as exc:
            raise CityFormatError(f"{path}: {exc}") from None

    @classmethod
    def preset(cls, name: str) -> City:
        """A city shipped with the package: one of :data:`FIXED_CITIES` (loaded once)."""
        if name not in FIXED_CITIES:
            raise ValueError(f"unknown city preset {name!r}; fixed cities are {FIXED_CITIES}")
        if name not in _shipped:
            path = resources.files("uavdqn.world") / "data" / f"{name}.json"
            with resources.as_file(path) as p:
                _shipped[name] = cls.load(p)
        return _shipped[name]


#: Names of the cities shipped as files in ``uavdqn/world/data``.
FIXED_CITIES = ("paper", "tiny", "helsinki")
_shipped: dict[str, City] = {}


# ---------------------------------------------------------------------- travelling packed


def packed_reduction(city: City) -> tuple:
    """pickle's reduction of ``city`` with its trees, and its buildings when all are boxes, as
    two float arrays, for a pickler's ``dispatch_table``.

    Each of them is otherwise about five Python objects, which cost most of a generated
    city's pickling and unpickling, and the garbage collector's time while it lives. The
    unpickled city builds them, equal value for value, only when they are first read
    (:meth:`City.__getattr__`): the city workers' cities reach an env that never reads them.
    Every city that validation or the generator makes holds floats, which the arrays keep
    exactly."""
    state = dict(city.__dict__)
    packed = state.pop("_packed", None)
    if packed is None:  # (a packed city not yet read travels on as it came)
        buildings = state.pop("buildings")
        del state["trees"]
        if all(b.footprint is None for b in buildings):
            buildings = np.array([(*b.center, *b.size, b.height) for b in buildings],
                                 dtype=np.float64).reshape(-1, 5)
        from uavdqn.world.geometry import tree_columns  # (geometry reads cities)

        packed = (buildings, tree_columns(city))
    state["_packed"] = packed
    return _arrive, (state,)


def _arrive(state: dict[str, Any]) -> City:
    city = object.__new__(City)
    city.__dict__.update(state)
    return city


def _unpack(buildings: tuple | np.ndarray, trees: np.ndarray
            ) -> tuple[tuple[Building, ...], tuple[Tree, ...]]:
    if isinstance(buildings, np.ndarray):
        buildings = tuple(Building(center=(cx, cy), size=(sx, sy), height=h)
                          for cx, cy, sx, sy, h in buildings.tolist())
    return buildings, tuple(
        Tree(position=(x, y), trunk_radius=tr, trunk_height=th,
             crown=Crown(shape="cone" if cone else "sphere", radius=r, center_z=cz, base_z=bz,
                         top_z=tz))
        for x, y, tr, th, r, cz, bz, tz, cone in trees.tolist())


# ---------------------------------------------------------------------- helpers


def _pose_to_dict(p: Pose) -> dict[str, Any]:
    return {"position": list(p.position), "yaw_deg": p.yaw_deg}


def _destination_to_dict(d: Destination) -> dict[str, Any]:
    return {"position": list(d.position), "radius": d.radius}


def _building_to_dict(b: Building) -> dict[str, Any]:
    if b.footprint is not None:
        return {"footprint": [list(p) for p in b.footprint], "height": b.height}
    return {"center": list(b.center), "size": list(b.size), "height": b.height}


def _tree_to_dict(t: Tree) -> dict[str, Any]:
    c = t.crown
    crown: dict[str, Any] = {"shape": c.shape, "radius": c.radius}
    if c.shape == "sphere":
        crown["center_z"] = c.center_z
    else:
        crown["base_z"] = c.base_z
        crown["top_z"] = c.top_z
    return {"position": list(t.position), "trunk_radius": t.trunk_radius,
            "trunk_height": t.trunk_height, "crown": crown}


def _route(data: Mapping) -> tuple[Pose, Destination]:
    """The ``start`` and ``destination`` entries, checked field by field."""
    start_d = _mapping(data, "start", "start")
    _only(start_d, ("position", "yaw_deg"), "start")
    start = Pose(
        position=_vector(start_d, "position", "start.position", 3),
        yaw_deg=_number(start_d, "yaw_deg", "start.yaw_deg", default=0.0),
    )
    dest_d = _mapping(data, "destination", "destination")
    _only(dest_d, ("position", "radius"), "destination")
    dest = Destination(
        position=_vector(dest_d, "position", "destination.position", 3),
        radius=_number(dest_d, "radius", "destination.radius", default=3.0, positive=True),
    )
    return start, dest


def _only(d: Mapping, keys: Sequence[str], where: str) -> None:
    """Refuse keys of ``d`` outside ``keys`` (a misspelt key would silently fall back to a
    default)."""
    unknown = sorted(set(d) - set(keys))
    if unknown:
        raise CityFormatError(f"{where}: unknown key(s) {unknown}; it takes {sorted(keys)} "
                              "(a misspelling?)")


def _mapping(d: Mapping, key: str, where: str) -> Mapping:
    if key not in d:
        raise CityFormatError(f"{where}: missing; add it (see the city format in docs/design.md)")
    v = d[key]
    if not isinstance(v, Mapping):
        raise CityFormatError(f"{where}: expected an object, got {type(v).__name__}")
    return v


def _list(d: Mapping, key: str) -> Sequence:
    if key not in d:
        raise CityFormatError(f"{key}: missing; write \"{key}\": [] for a city without any")
    v = d[key]
    if not isinstance(v, list):
        raise CityFormatError(f"{key}: expected a list, got {type(v).__name__}")
    return v


def _as_float(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise CityFormatError(f"{where}: expected a number, got {type(v).__name__} {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise CityFormatError(f"{where}: must be finite, got {v!r}")
    return f


def _number(d: Mapping, key: str, where: str, *, default: float | None = None,
            positive: bool = False) -> float:
    if key not in d:
        if default is None:
            raise CityFormatError(f"{where}: missing; add a number")
        return default
    f = _as_float(d[key], where)
    if positive and f <= 0:
        raise CityFormatError(f"{where}: must be greater than 0, got {f}")
    return f


def _vector(d: Mapping, key: str, where: str, n: int, *, positive: bool = False) -> tuple:
    if key not in d:
        raise CityFormatError(f"{where}: missing; add a list of {n} numbers")
    v = d[key]
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise CityFormatError(f"{where}: expected a list of {n} numbers, got {v!r}")
    out = tuple(_as_float(x, f"{where}[{i}]") for i, x in enumerate(v))
    if positive:
        for i, x in enumerate(out):
            if x <= 0:
                raise CityFormatError(f"{where}[{i}]: must be greater than 0, got {x}")
    return out


def _building(b: Any, where: str, size: tuple, fmt: str) -> Building:
    if not isinstance(b, Mapping):
        raise CityFormatError(f"{where}: expected an object, got {type(b).__name__}")
    height = _number(b, "height", f"{where}.height", positive=True)
    if "footprint" in b:
        if fmt != FORMAT:
            raise CityFormatError(f"{where}.footprint: polygon footprints need format "
                                  f"{FORMAT!r}, the file says {fmt!r}; change its format")
        if "center" in b or "size" in b:
            raise CityFormatError(f"{where}: give either footprint or center and size, not both")
        _only(b, ("footprint", "height"), where)
        pts = b["footprint"]
        if not isinstance(pts, list):
            raise CityFormatError(f"{where}.footprint: expected a list of [x, y] points, got "
                                  f"{type(pts).__name__}")
        corners = []
        for k, p in enumerate(pts):
            if not isinstance(p, (list, tuple)) or len(p) != 2:
                raise CityFormatError(f"{where}.footprint[{k}]: expected [x, y], got {p!r}")
            corners.append(tuple(_as_float(v, f"{where}.footprint[{k}][{j}]")
                                 for j, v in enumerate(p)))
        try:
            building = Building.from_footprint(corners, height)
        except ValueError as exc:
            raise CityFormatError(f"{where}.footprint: {exc}") from None
    else:
        _only(b, ("center", "size", "height"), where)
        building = Building(
            center=_vector(b, "center", f"{where}.center", 2),
            size=_vector(b, "size", f"{where}.size", 2, positive=True),
            height=height,
        )
    x0, y0, _, x1, y1, z1 = building.bounds
    if x0 < 0 or y0 < 0 or x1 > size[0] or y1 > size[1]:
        raise CityFormatError(
            f"{where}: footprint x {x0:g}..{x1:g}, y {y0:g}..{y1:g} lies outside the map "
            f"(0..{size[0]:g}, 0..{size[1]:g}); move or shrink it"
        )
    if z1 > size[2]:
        raise CityFormatError(
            f"{where}.height: {z1:g} is above the ceiling size[2] = {size[2]:g}; "
            "lower it or raise the ceiling"
        )
    return building


def _tree(t: Any, where: str, size: tuple) -> Tree:
    if not isinstance(t, Mapping):
        raise CityFormatError(f"{where}: expected an object, got {type(t).__name__}")
    _only(t, ("position", "trunk_radius", "trunk_height", "crown"), where)
    pos = _vector(t, "position", f"{where}.position", 2)
    trunk_r = _number(t, "trunk_radius", f"{where}.trunk_radius", positive=True)
    trunk_h = _number(t, "trunk_height", f"{where}.trunk_height", positive=True)
    c = _mapping(t, "crown", f"{where}.crown")
    shape = c.get("shape")
    if shape not in _CROWN_SHAPES:
        raise CityFormatError(f"{where}.crown.shape: expected 'sphere' or 'cone', got {shape!r}")
    _only(c, ("shape", "radius", "center_z") if shape == "sphere" else
          ("shape", "radius", "base_z", "top_z"), f"{where}.crown")
    radius = _number(c, "radius", f"{where}.crown.radius", positive=True)
    if shape == "sphere":
        cz = _number(c, "center_z", f"{where}.crown.center_z")
        if cz - radius < 0:
            raise CityFormatError(
                f"{where}.crown.center_z: the sphere crown reaches below the ground "
                f"(center_z - radius = {cz - radius:g}); raise center_z or shrink the radius"
            )
        crown = Crown(shape="sphere", radius=radius, center_z=cz)
    else:
        bz = _number(c, "base_z", f"{where}.crown.base_z")
        tz = _number(c, "top_z", f"{where}.crown.top_z")
        if bz < 0:
            raise CityFormatError(f"{where}.crown.base_z: must be >= 0 (the ground), got {bz:g}")
        if tz <= bz:
            raise CityFormatError(
                f"{where}.crown.top_z: must be above base_z ({bz:g}), got {tz:g}"
            )
        crown = Crown(shape="cone", radius=radius, base_z=bz, top_z=tz)
    tree = Tree(position=pos, trunk_radius=trunk_r, trunk_height=trunk_h, crown=crown)
    r = tree.footprint_radius
    if pos[0] - r < 0 or pos[1] - r < 0 or pos[0] + r > size[0] or pos[1] + r > size[1]:
        raise CityFormatError(
            f"{where}: the tree (reach {r:g} m around {pos[0]:g}, {pos[1]:g}) lies outside the "
            f"map (0..{size[0]:g}, 0..{size[1]:g}); move it inwards"
        )
    if tree.height > size[2]:
        raise CityFormatError(
            f"{where}: the tree top {tree.height:g} is above the ceiling {size[2]:g}"
        )
    return tree


def _check_point_free(city: City, p: tuple, where: str) -> None:
    sx, sy, sz = city.size
    if not (0 < p[0] < sx and 0 < p[1] < sy and 0 < p[2] < sz):
        raise CityFormatError(
            f"{where}: {list(p)} is outside the map (0..{sx:g}, 0..{sy:g}, 0..{sz:g})"
        )
    from uavdqn.world.geometry import obstacle_clearance

    clearance, index, kind = obstacle_clearance(city, p)
    if clearance <= 0:
        label = "buildings" if kind == "building" else "trees"
        raise CityFormatError(
            f"{where}: {list(p)} is inside an obstacle ({label}[{index}]); move it into free space"
        )
