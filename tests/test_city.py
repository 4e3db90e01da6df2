"""The city model and the uavdqn.city/1 and /2 file formats: round trips and every bad-file
case."""

from __future__ import annotations

import copy
import json
import os
import pickle

import numpy as np
import pytest

from reference import polygon_city
from uavdqn import City, CityFormatError
from uavdqn.envs.prefetch import _dumps, _loads
from uavdqn.world import SceneBatch, generate_city
from uavdqn.world.geometry import city_primitives
from uavdqn.world.occupancy import OccupancyGrid


@pytest.mark.parametrize("name", ["tiny", "paper", "medium"])
def test_round_trip_through_dict_and_file(name, tmp_path):
    city = generate_city("medium", seed=2) if name == "medium" else City.preset(name)
    assert City.from_dict(city.to_dict()) == city
    path = city.save(tmp_path / "sub" / "city.json")
    assert json.loads(path.read_text())["format"] == "uavdqn.city/1"
    assert City.load(path) == city
    assert City.load(path).to_dict() == city.to_dict()


def test_design_md_example_loads():
    doc = {
        "format": "uavdqn.city/1", "name": "paper", "size": [200.0, 200.0, 80.0],
        "buildings": [{"center": [40.0, 25.0], "size": [12.0, 18.0], "height": 35.0}],
        "trees": [{"position": [60.0, 10.0], "trunk_radius": 0.3, "trunk_height": 3.0,
                   "crown": {"shape": "sphere", "radius": 2.5, "center_z": 5.0}},
                  {"position": [64.0, 10.0], "trunk_radius": 0.25, "trunk_height": 2.0,
                   "crown": {"shape": "cone", "radius": 2.0, "base_z": 2.0, "top_z": 9.0}}],
        "start": {"position": [10.0, 10.0, 5.0], "yaw_deg": 0.0},
        "destination": {"position": [180.0, 170.0, 10.0], "radius": 3.0},
    }
    city = City.from_dict(doc)
    assert city.buildings[0].bounds == (34.0, 16.0, 0.0, 46.0, 34.0, 35.0)
    assert city.trees[1].crown.top == 9.0


def _base() -> dict:
    return City.preset("tiny").to_dict()


def _set(doc: dict, path: str, value) -> dict:
    doc = copy.deepcopy(doc)
    keys = path.split(".")
    target = doc
    for k in keys[:-1]:
        target = target[int(k)] if k.isdigit() else target[k]
    last = keys[-1]
    if value is _DELETE:
        del target[last]
    elif last.isdigit():
        target[int(last)] = value
    else:
        target[last] = value
    return doc


_DELETE = object()

BAD = [
    ("format", _DELETE, "format"),
    ("format", "uavdqn.city/3", "format"),
    ("size", _DELETE, "size: missing"),
    ("size", [40.0, 40.0], "size: expected a list of 3"),
    ("size.0", -5.0, r"size\[0\]: must be greater than 0"),
    ("size.1", float("nan"), r"size\[1\]: must be finite"),
    ("size.2", float("inf"), r"size\[2\]: must be finite"),
    ("size.0", "40", r"size\[0\]: expected a number"),
    ("size.0", True, r"size\[0\]: expected a number"),
    ("buildings", {"a": 1}, "buildings: expected a list"),
    ("buildings.0", 3, r"buildings\[0\]: expected an object"),
    ("buildings.0.height", _DELETE, r"buildings\[0\].height: missing"),
    ("buildings.0.height", "tall", r"buildings\[0\].height: expected a number"),
    ("buildings.0.height", 0.0, r"buildings\[0\].height: must be greater than 0"),
    ("buildings.0.height", 50.0, r"buildings\[0\].height: .*above the ceiling"),
    ("buildings.0.size", [8.0, -1.0], r"buildings\[0\].size\[1\]: must be greater than 0"),
    ("buildings.0.center", [39.0, 20.0], r"buildings\[0\]: .*outside the map"),
    ("trees.0.crown.shape", "cube", r"trees\[0\].crown.shape"),
    ("trees.0.crown", _DELETE, r"trees\[0\].crown: missing"),
    ("trees.0.trunk_radius", -0.1, r"trees\[0\].trunk_radius: must be greater than 0"),
    ("trees.0.position", [0.5, 20.0], r"trees\[0\]: .*outside the map"),
    ("trees.1.crown.top_z", 1.0, r"trees\[1\].crown.top_z: must be above base_z"),
    ("trees.0.crown.center_z", 1.0, r"trees\[0\].crown.center_z: .*below the ground"),
    ("start", _DELETE, "start: missing"),
    ("start.position", [20.0, 20.0, 4.0],
     r"start.position: .*inside an obstacle \(buildings\[0\]\)"),
    ("start.position", [12.0, 31.0, 4.5], r"start.position: .*inside an obstacle \(trees\[0\]\)"),
    ("start.position", [5.0, 20.0, -1.0], "start.position: .*outside the map"),
    ("destination.position", [35.0, 20.0, 25.0], "destination.position: .*outside the map"),
    ("destination.position", [20.0, 20.0, 13.0], "destination.position: .*inside an obstacle"),
    ("destination.radius", -1.0, "destination.radius: must be greater than 0"),
    ("start.yaw_deg", None, "start.yaw_deg: expected a number"),
]


@pytest.mark.parametrize(("path", "value", "message"), BAD, ids=[f"{p}={v!r}" for p, v, _ in BAD])
def test_bad_city_is_refused_naming_the_field(path, value, message):
    with pytest.raises(CityFormatError, match=message):
        City.from_dict(_set(_base(), path, value))


def test_city_format_error_is_a_value_error():
    assert issubclass(CityFormatError, ValueError)
    with pytest.raises(ValueError, match="JSON object"):
        City.from_dict([1, 2, 3])


def test_bad_files_name_the_file_and_the_problem(tmp_path):
    bad_json = tmp_path / "broken.json"
    bad_json.write_text("{ not json")
    with pytest.raises(CityFormatError, match=r"broken\.json: not valid JSON"):
        City.load(bad_json)
    bad_field = tmp_path / "bad.json"
    bad_field.write_text(json.dumps(_set(_base(), "size.0", 0.0)))
    with pytest.raises(CityFormatError, match=r"bad.json: size\[0\]"):
        City.load(bad_field)
    with pytest.raises(FileNotFoundError):
        City.load(tmp_path / "missing.json")


def test_a_failed_save_keeps_the_previous_file(tmp_path, monkeypatch, tiny):
    path = tiny.save(tmp_path / "city.json")
    before = path.read_text()
    other = generate_city("easy", seed=1)

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        other.save(path)
    assert path.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["city.json"]  # no temporary left behind


# ---------------------------------------------------------------------- polygon footprints


def test_polygon_city_round_trips_as_format_2(tmp_path):
    city = polygon_city()
    path = city.save(tmp_path / "poly.json")
    assert json.loads(path.read_text())["format"] == "uavdqn.city/2"
    assert City.load(path) == city
    pentagon = city.buildings[4]  # written clockwise: stored counter-clockwise
    assert pentagon.footprint[0] == (15.0, 40.0) and pentagon.footprint[1] == (22.0, 42.0)
    assert pentagon.bounds == (10.0, 40.0, 0.0, 22.0, 54.0, 7.5)
    assert city.buildings[5].footprint is None  # a box stays a box in a /2 file


def test_closed_rings_are_accepted_as_osm_and_geojson_write_them():
    doc = polygon_city().to_dict()
    ring = doc["buildings"][0]["footprint"]
    doc["buildings"][0]["footprint"] = [*ring, ring[0]]
    assert City.from_dict(doc) == polygon_city()


def _poly_doc(footprint, fmt="uavdqn.city/2", **extra):
    doc = _base()
    doc["format"] = fmt
    doc["buildings"][0] = {"footprint": footprint, "height": 12.0, **extra}
    return doc


BAD_FOOTPRINTS = [
    ([[1, 1], [5, 5], [5, 1], [1, 5]], {}, "uavdqn.city/2", r"buildings\[0\].footprint: is "
     r"self-intersecting \(edge 0-1 meets edge 2-3\)"),
    ([[1, 1], [3, 3], [6, 6]], {}, "uavdqn.city/2", r"footprint: is degenerate"),
    ([[1, 1], [5, 5]], {}, "uavdqn.city/2", r"footprint: needs at least 3 distinct points"),
    ([[1, 1], [5, 1], [5, 1], [1, 5]], {}, "uavdqn.city/2", r"footprint: point 1 repeats"),
    ([[1, 1], [5, 1], [9, 1], [3, 1], [1, 5]], {}, "uavdqn.city/2", "self-intersecting"),
    ([[30, 30], [45, 30], [45, 35]], {}, "uavdqn.city/2", r"buildings\[0\]: .*outside the map"),
    ([[1, 1], [5, 1], [1, 5]], {}, "uavdqn.city/1", r"footprint: polygon footprints need "
     r"format 'uavdqn.city/2'"),
    ([[1, 1], [5, 1], [1, 5]], {"center": [3, 3]}, "uavdqn.city/2", "either footprint or"),
    ([[1, 1], [5, 1], [1]], {}, "uavdqn.city/2", r"footprint\[2\]: expected \[x, y\]"),
    ([[1, 1], [5, "a"], [1, 5]], {}, "uavdqn.city/2", r"footprint\[1\]\[1\]: expected a number"),
    ({"x": 1}, {}, "uavdqn.city/2", r"footprint: expected a list of \[x, y\] points"),
]


@pytest.mark.parametrize(("footprint", "extra", "fmt", "message"), BAD_FOOTPRINTS,
                         ids=[m[:30] for *_, m in BAD_FOOTPRINTS])
def test_bad_footprint_is_refused_naming_the_field(footprint, extra, fmt, message):
    with pytest.raises(CityFormatError, match=message):
        City.from_dict(_poly_doc(footprint, fmt, **extra))


@pytest.mark.parametrize("ring", [
    [(0, 0), (4, 0), (4, 4), (0, 4)],
    [(0, 0), (10, 0), (10, 10), (6, 10), (6, 3), (4, 3), (4, 10), (0, 10)],  # a U
    [(0, 0), (2, 0), (2, 0.5), (4, 0.5), (4, 0), (6, 0), (6, 3), (3, 1.5), (0, 3)],  # a notch
    [(0, 0), (3, 0), (6, 0), (6, 2), (0, 2)],  # a collinear corner
])
def test_triangulation_covers_the_polygon_exactly(ring):
    from uavdqn.world.polygon import check_footprint, signed_area, triangulate

    pts = check_footprint(ring)
    tris = triangulate(pts)
    assert all(signed_area(t) > 0 for t in tris)
    assert sum(signed_area(t) for t in tris) == pytest.approx(signed_area(pts))
    assert len(tris) <= len(pts) - 2


def _packed(obj):
    """``obj`` sent as a city worker sends a new city."""
    return _loads(_dumps(obj, None), None)


@pytest.mark.parametrize("name", ["medium", "hard", "walls", "forest", "paper", "polygons"])
def test_a_packed_city_arrives_equal_and_builds_its_obstacles_when_read(name):
    """A city that travels packed (the city workers') is the city it was, value for value and
    type for type, and holds its buildings and trees as columns until they are read."""
    city = (polygon_city() if name == "polygons" else City.preset(name) if name == "paper"
            else generate_city(name, seed=4))
    SceneBatch.from_city(city)  # something derived travels with it
    arrived = _packed(city)
    assert "trees" not in vars(arrived) and "buildings" not in vars(arrived)
    again = pickle.loads(pickle.dumps(arrived))  # unread, it travels on packed
    assert "trees" not in vars(again)
    for other in (arrived, again):
        assert other == city and hash(other) == hash(city)
        assert json.dumps(other.to_dict()) == json.dumps(city.to_dict())
        assert [type(v) for t in other.trees for v in (*t.position, t.crown.radius)] == \
            [type(v) for t in city.trees for v in (*t.position, t.crown.radius)]
        assert "_packed" not in vars(other)
    assert arrived.has_derived(("scene", 6.0), route=False)
    with pytest.raises(AttributeError, match="no attribute 'roads'"):
        _ = arrived.roads


@pytest.mark.parametrize("name", ["medium", "hard", "walls", "forest", "downtown", "mixed"])
def test_a_generated_city_is_born_packed_and_reads_as_its_validated_file(name):
    """The generator makes a city from its layout's rows (``City._from_rows``): until its
    buildings and trees are read it holds no object per building or tree, nor do its routes;
    its primitives and occupancy are those of the same city read from its file, bit for bit;
    read, its buildings and trees are that city's, value for value and type for type."""
    city = generate_city(name, seed=7)
    reference = City.from_dict(json.loads(json.dumps(city.to_dict())))  # validated objects
    fresh = generate_city(name, seed=7)
    routed = fresh.with_route(fresh.start, fresh.destination)
    for unread in (fresh, routed):
        assert "buildings" not in vars(unread) and "trees" not in vars(unread)
    for a, b in zip(city_primitives(routed), city_primitives(reference)):
        assert a.dtype == b.dtype and np.array_equal(a, b)
    assert np.array_equal(OccupancyGrid.from_city(fresh, 2.0, 0.5).blocked,
                          OccupancyGrid.from_city(reference, 2.0, 0.5).blocked)
    assert "buildings" not in vars(fresh) and "trees" not in vars(routed)
    assert routed == reference and hash(routed) == hash(reference)

    def fields(c):
        return [(type(v), v) for b in c.buildings for v in (*b.center, *b.size, b.height)] \
            + [(type(v), v) for t in c.trees for v in (*t.position, t.trunk_radius,
                                                         t.trunk_height, t.crown.radius,
                                                         t.crown.center_z, t.crown.base_z,
                                                         t.crown.top_z)] \
            + [(type(t.crown.shape), t.crown.shape) for t in c.trees] \
            + [(type(b.footprint), b.footprint) for b in c.buildings]
    assert fields(city) == fields(reference)
