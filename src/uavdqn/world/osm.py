"""Real cities from OpenStreetMap: buildings with polygon footprints, and trees.

:func:`import_osm` reads an ``.osm.pbf`` extract with pyrosm (the optional ``osm`` extra,
``pip install "uavdqn[osm]"``) and returns a :class:`~uavdqn.world.city.City` in format
``uavdqn.city/2``:

- **Buildings** are the extract's ``building=*`` polygons (a multipolygon gives one building per
  part; courtyards, the polygons' holes, are filled). Heights come from the ``height`` tag
  (metres, or feet written ``40'``), else from ``building:levels`` x :data:`LEVEL_HEIGHT`, else
  from :data:`DEFAULT_HEIGHTS` by building type (``yes`` and unknown types: 10 m). A height
  above :data:`MAX_HEIGHT` (a typo or vandalism: ``height=99999``) is capped there and counted.
  Footprints are simplified to :data:`SIMPLIFY` metres; a footprint that is still not a simple
  polygon is repaired by shapely's ``make_valid`` (its largest part is kept) or dropped, and
  counted.
- **Trees** are the ``natural=tree`` nodes, plus trees scattered at random (``seed``) inside
  ``landuse=forest``, ``natural=wood`` and ``leisure=park`` areas, one per
  :data:`PARK_TREE_AREA` square metres, never inside a building or too near another tree.
- **Coordinates** go through a local azimuthal equidistant projection centred on the map
  (pyproj, through geopandas): its scale error at distance d from the centre is about
  (d / 6371 km)^2 / 6, below 1e-6 over 10 km, far under the 0.1% a city map needs. x runs
  east and y north, from a margin of :data:`MARGIN` metres.
- **The route**: a start and a destination at 4-10 m, between :data:`ROUTE_RANGE` metres
  apart, such that the straight line between them is blocked and the planner reaches the
  destination (:func:`uavdqn.world.generator.place_route`); give them to override.
- **Attribution**: the city records OpenStreetMap's (ODbL 1.0) in its ``attribution`` field.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from uavdqn.errors import UserError
from uavdqn.world.city import Building, City, Crown, Destination, Pose, Tree
from uavdqn.world.generator import CitySpec, place_route
from uavdqn.world.polygon import check_footprint

#: Recorded in every imported city, as the ODbL asks.
ATTRIBUTION = ("Map data (c) OpenStreetMap contributors, available under the Open Database "
               "License (ODbL 1.0): https://www.openstreetmap.org/copyright")

#: Metres per storey for ``building:levels``.
LEVEL_HEIGHT = 3.0
#: The tallest building an import keeps (m); taller tags are capped here and counted.
MAX_HEIGHT = 150.0
#: The largest ``size`` (m) an import cuts out: beyond it the planner's grid does not fit.
MAX_SIZE = 3000.0
#: Heights in metres by ``building`` value when neither ``height`` nor ``building:levels`` is
#: tagged; any other value gets :data:`DEFAULT_HEIGHT`.
DEFAULT_HEIGHTS = {
    "house": 7.0, "detached": 7.0, "semidetached_house": 7.0, "terrace": 9.0,
    "bungalow": 4.0, "residential": 12.0, "apartments": 15.0, "dormitory": 15.0,
    "hotel": 18.0, "office": 18.0, "commercial": 15.0, "retail": 6.0, "supermarket": 6.0,
    "industrial": 8.0, "warehouse": 8.0, "hangar": 10.0, "church": 20.0, "cathedral": 30.0,
    "chapel": 8.0, "mosque": 15.0, "temple": 12.0, "school": 12.0, "university": 15.0,
    "college": 15.0, "hospital": 18.0, "public": 15.0, "civic": 15.0, "government": 15.0,
    "train_station": 12.0, "transportation": 8.0, "museum": 15.0, "stadium": 20.0,
    "garage": 3.0, "garages": 3.0, "carport": 3.0, "shed": 3.0, "hut": 3.0, "cabin": 4.0,
    "kiosk": 3.0, "roof": 4.0, "toilets": 3.0, "service": 4.0, "greenhouse": 4.0,
}
DEFAULT_HEIGHT = 10.0
#: Douglas-Peucker tolerance for footprints, in metres.
SIMPLIFY = 0.3
#: Footprints smaller than this (m^2) are dropped: sheds of a few square metres, mapping slips.
MIN_FOOTPRINT = 4.0
#: Square metres of park or forest per scattered tree.
PARK_TREE_AREA = 200.0
#: Free border round the data, in metres.
MARGIN = 5.0
#: Straight-line distance range between the chosen start and destination, in metres.
ROUTE_RANGE = (120.0, 260.0)


class OSMImportError(UserError, ValueError):
    """An OpenStreetMap import cannot go ahead (no pyrosm, a bad file or bounding box, no
    buildings); the message says how to fix it."""


def parse_height(value: Any) -> float | None:
    """A ``height`` tag in metres: ``"12"``, ``"12.5 m"``, ``"40'"`` (feet); None when it
    cannot be read or is not positive."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return None
    text = str(value).strip().lower().replace(",", ".")
    m = re.match(r"^([0-9]*\.?[0-9]+)\s*(m|meters|metres|ft|'|feet)?$", text)
    if not m:
        return None
    h = float(m.group(1)) * (0.3048 if m.group(2) in ("ft", "'", "feet") else 1.0)
    return h if h > 0 else None


def building_height(tags: dict[str, Any]) -> float:
    """A building's height from its tags, as the module docstring says."""
    h = parse_height(tags.get("height"))
    if h is not None:
        return h
    levels = parse_height(tags.get("building:levels"))
    if levels is not None:
        return max(levels, 1.0) * LEVEL_HEIGHT
    return DEFAULT_HEIGHTS.get(str(tags.get("building")), DEFAULT_HEIGHT)


def parse_bbox(text: str) -> tuple[float, float, float, float]:
    """``W,S,E,N`` in degrees, checked (west < east, south < north, on the globe)."""
    try:
        w, s, e, n = (float(v) for v in text.split(","))
    except ValueError:
        raise OSMImportError(f"--bbox {text!r}: give four numbers W,S,E,N in degrees, e.g. "
                             "24.935,60.164,24.953,60.179") from None
    if not (-180 <= w < e <= 180 and -90 <= s < n <= 90):
        raise OSMImportError(f"--bbox {text!r}: needs -180 <= W < E <= 180 and "
                             "-90 <= S < N <= 90")
    return w, s, e, n


def local_crs(lon0: float, lat0: float) -> str:
    """The PROJ string of the azimuthal equidistant projection centred on (lon0, lat0), in
    metres, x east and y north."""
    return f"+proj=aeqd +lat_0={lat0:.7f} +lon_0={lon0:.7f} +datum=WGS84 +units=m +no_defs"


def _require_pyrosm():
    try:
        import pyrosm
    except ImportError:
        raise OSMImportError('importing OpenStreetMap needs the osm extra: '
                             'pip install "uavdqn[osm]" (pyrosm)') from None
    return pyrosm


def _polygons(geom) -> list:
    """The polygon parts of a (multi)polygon geometry, holes filled."""
    from shapely.geometry import Polygon

    if geom is None or geom.is_empty:
        return []
    if geom.geom_type == "Polygon":
        return [Polygon(geom.exterior)]
    if geom.geom_type in ("MultiPolygon", "GeometryCollection"):
        return [p for g in geom.geoms for p in _polygons(g)]
    return []


def _clip(geom, area) -> list:
    """The polygon parts of ``geom`` inside ``area`` (invalid OSM geometry repaired first)."""
    from shapely import make_valid

    if geom is None or geom.is_empty:
        return []
    if not geom.is_valid:
        geom = make_valid(geom)
    return _polygons(geom.intersection(area))


def _footprint(poly) -> list[tuple[float, float]] | None:
    """A simple polygon's ring, simplified and rounded to centimetres, or None."""
    from shapely import make_valid

    poly = poly.simplify(SIMPLIFY, preserve_topology=True)
    for attempt in range(2):
        ring = [(round(x, 2), round(y, 2)) for x, y in poly.exterior.coords[:-1]]
        ring = [p for i, p in enumerate(ring) if p != ring[i - 1]]
        try:
            return check_footprint(ring)
        except ValueError:
            if attempt:
                return None
            parts = _polygons(make_valid(poly))
            if not parts:
                return None
            poly = max(parts, key=lambda p: p.area)
    return None


def import_osm(path: str | Path, *, bbox: Sequence[float] | None = None,
               size: float | None = None, seed: int = 0, name: str | None = None,
               start: Sequence[float] | None = None,
               destination: Sequence[float] | None = None) -> tuple[City, dict[str, int]]:
    """Build a city from an OpenStreetMap ``.osm.pbf`` extract.

    Args:
        path: the extract.
        bbox: (west, south, east, north) in degrees to cut out; default the whole extract.
        size: keep only a square of this many metres round the centre of the data.
        seed: seeds the scattered park trees and the route.
        name: the city's name (default: the file's stem).
        start, destination: (x, y, z) in the city's metres, to override the chosen route.

    Returns:
        The city and counts of what was read, kept and dropped (for the command's report).

    Raises:
        OSMImportError: no pyrosm, an unreadable file, no buildings in the area, or no route.
    """
    pyrosm = _require_pyrosm()
    import geopandas as gpd
    from shapely.affinity import translate
    from shapely.geometry import Point, box

    path = Path(path)
    if not path.is_file():
        raise OSMImportError(f"{path}: no such file; give an .osm.pbf extract")
    try:
        with warnings.catch_warnings():  # pyrosm and geopandas warn about their own internals
            warnings.simplefilter("ignore")
            osm = pyrosm.OSM(str(path), bounding_box=list(bbox) if bbox else None)
            buildings = osm.get_buildings()
    except Exception as exc:  # pyrosm raises many kinds on a file that is not a PBF
        raise OSMImportError(f"{path}: could not read it as an OpenStreetMap PBF extract "
                             f"({type(exc).__name__}: {exc})") from None
    if buildings is None or len(buildings) == 0:
        raise OSMImportError(f"{path}: no buildings in the area; give a larger --bbox")
    lon0, lat0 = np.asarray(buildings.total_bounds).reshape(2, 2).mean(axis=0)
    crs = local_crs(lon0, lat0)
    buildings = buildings.to_crs(crs)

    def layer(custom: dict) -> gpd.GeoDataFrame | None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gdf = osm.get_data_by_custom_criteria(custom_filter=custom, filter_type="keep",
                                                  keep_nodes=True, keep_ways=True,
                                                  keep_relations=True)
        return None if gdf is None or len(gdf) == 0 else gdf.to_crs(crs)

    tree_nodes = layer({"natural": ["tree"]})
    green = [g for g in (layer({"leisure": ["park"]}), layer({"landuse": ["forest"]}),
                         layer({"natural": ["wood"]})) if g is not None]

    x0, y0, x1, y1 = buildings.total_bounds
    if size is not None:
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        x0, y0, x1, y1 = cx - size / 2, cy - size / 2, cx + size / 2, cy + size / 2
    area = box(x0, y0, x1, y1)
    shift = (MARGIN - x0, MARGIN - y0)
    sx, sy = x1 - x0 + 2 * MARGIN, y1 - y0 + 2 * MARGIN
    counts = {"osm_buildings": len(buildings), "buildings": 0, "dropped_buildings": 0,
              "capped_heights": 0,
              "tree_nodes": 0 if tree_nodes is None else int(
                  (tree_nodes.geometry.geom_type == "Point").sum()),
              "trees": 0, "park_trees": 0}

    kept: list[Building] = []
    shapes = []
    for geom, tags in zip(buildings.geometry, buildings.to_dict("records"), strict=True):
        height = round(building_height(tags), 1)
        if height > MAX_HEIGHT:
            counts["capped_heights"] += 1
            height = MAX_HEIGHT
        for poly in _clip(geom, area):
            if poly.area < MIN_FOOTPRINT:
                counts["dropped_buildings"] += 1
                continue
            placed_poly = translate(poly, *shift)
            ring = _footprint(placed_poly)
            if ring is None:
                counts["dropped_buildings"] += 1
                continue
            kept.append(Building.from_footprint(ring, height))
            shapes.append(placed_poly)
    if not kept:
        raise OSMImportError(f"{path}: no building footprint in the area survived; give a "
                             "larger --bbox or --size")
    counts["buildings"] = len(kept)
    from shapely.prepared import prep

    near_building = prep(gpd.GeoSeries(shapes).union_all().buffer(3.0))

    rng = np.random.default_rng(seed)
    trees: list[Tree] = []
    placed: dict[tuple[int, int], list[tuple[float, float]]] = {}  # 4 m cells

    def add_tree(x: float, y: float, spacing: float) -> bool:
        """Add a tree at (x, y) unless it is off the map, within ``spacing`` (<= 4 m) of
        another or within 3 m of a building."""
        if not (MARGIN < x < sx - MARGIN and MARGIN < y < sy - MARGIN):
            return False
        i, j = int(x // 4), int(y // 4)
        if any((x - a) ** 2 + (y - b) ** 2 < spacing ** 2
               for di in (-1, 0, 1) for dj in (-1, 0, 1)
               for a, b in placed.get((i + di, j + dj), ())):
            return False
        if near_building.contains(Point(x, y)):
            return False
        radius = round(float(rng.uniform(1.8, 3.2)), 2)
        trunk = round(float(rng.uniform(2.0, 3.5)), 2)
        crown = (Crown(shape="sphere", radius=radius, center_z=round(trunk + 0.8 * radius, 2))
                 if rng.random() < 0.75 else
                 Crown(shape="cone", radius=radius, base_z=round(trunk * 0.8, 2),
                       top_z=round(trunk + 3.0 * radius, 2)))
        trees.append(Tree(position=(round(x, 2), round(y, 2)),
                          trunk_radius=round(float(rng.uniform(0.15, 0.35)), 2),
                          trunk_height=trunk, crown=crown))
        placed.setdefault((i, j), []).append((x, y))
        return True

    if tree_nodes is not None:
        for g in tree_nodes.geometry:
            if g is not None and g.geom_type == "Point":
                counts["trees"] += add_tree(g.x + shift[0], g.y + shift[1], 1.5)
    for gdf in green:
        for geom in gdf.geometry:
            for poly in _clip(geom, area):
                poly = translate(poly, *shift)
                n = int(poly.area / PARK_TREE_AREA)
                bx0, by0, bx1, by1 = poly.bounds
                for _ in range(4 * n):
                    if n <= 0:
                        break
                    x, y = rng.uniform(bx0, bx1), rng.uniform(by0, by1)
                    if poly.contains(Point(x, y)) and add_tree(x, y, 4.0):
                        counts["park_trees"] += 1
                        n -= 1

    tallest = max([b.height for b in kept] + [t.height for t in trees])
    ceiling = round(max(40.0, tallest + 20.0), 1)
    kept = [replace(b, height=min(b.height, ceiling - 2.0)) for b in kept]
    size3 = (round(sx, 2), round(sy, 2), ceiling)
    city = City(name=name or path.name.split(".")[0].lower(), size=size3,
                buildings=tuple(kept), trees=tuple(trees),
                start=Pose(position=(0.0, 0.0, 0.0)), destination=Destination((0.0, 0.0, 0.0)),
                attribution=ATTRIBUTION)
    return choose_route(city, rng, start, destination), counts


def choose_route(city: City, rng: np.random.Generator, start: Sequence[float] | None = None,
                 destination: Sequence[float] | None = None) -> City:
    """The city with a start and a destination: as the module docstring says, or the given
    ones (checked: in free space inside the map)."""
    from uavdqn.world.city import CityFormatError

    diag = math.hypot(city.size[0], city.size[1])
    lo, hi = ROUTE_RANGE
    spec = CitySpec(size=city.size, altitude=(4.0, 10.0), clearance=3.0,
                    min_separation=min(0.99, lo / diag), max_separation=min(1.0, hi / diag),
                    max_tries=400)
    if start is None or destination is None:
        routed = place_route(city, spec, rng)
        if routed is None:
            raise OSMImportError("no start and destination with a blocked straight line and a "
                                 "planner route were found; give --start and --destination")
        if start is None and destination is None:
            return routed
        start = start or routed.start.position
        destination = destination or routed.destination.position
    s, d = tuple(float(v) for v in start), tuple(float(v) for v in destination)
    yaw = round(math.degrees(math.atan2(d[1] - s[1], d[0] - s[0])), 2)
    try:
        return city.with_route(Pose(position=s, yaw_deg=yaw), Destination(position=d, radius=3.0))
    except CityFormatError as exc:
        raise OSMImportError(f"--start/--destination: {exc}") from None
