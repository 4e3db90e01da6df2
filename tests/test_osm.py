"""OpenStreetMap import (the osm extra) and the shipped Helsinki city (no extra needed)."""

from __future__ import annotations

import json
import math
import sys

import gymnasium as gym
import numpy as np
import pytest

from uavdqn import City
from uavdqn.cli import main
from uavdqn.world import SceneBatch, shortest_path
from uavdqn.world.osm import (
    ATTRIBUTION,
    DEFAULT_HEIGHT,
    LEVEL_HEIGHT,
    OSMImportError,
    building_height,
    parse_bbox,
    parse_height,
)
from uavdqn.world.sweep import sweep


@pytest.mark.parametrize(("text", "metres"), [
    ("12", 12.0), ("12.5 m", 12.5), ("7,5", 7.5), ("40'", 12.192), ("30 ft", 9.144),
    ("tall", None), ("-3", None), ("0", None), (None, None), (float("nan"), None),
])
def test_height_tags_are_read_in_metres(text, metres):
    h = parse_height(text)
    assert h == (None if metres is None else pytest.approx(metres))


def test_building_height_prefers_height_then_levels_then_the_type_default():
    assert building_height({"height": "21", "building:levels": "3"}) == 21.0
    assert building_height({"building:levels": "5", "building": "house"}) == 5 * LEVEL_HEIGHT
    assert building_height({"building": "house"}) == 7.0
    assert building_height({"building": "yes"}) == DEFAULT_HEIGHT
    assert building_height({"building": "church", "height": "n/a"}) == 20.0


@pytest.mark.parametrize("text", ["1,2,3", "a,b,c,d", "3,2,1,4", "1,5,3,4", "0,-95,1,1"])
def test_bad_bbox_is_one_line(text):
    with pytest.raises(OSMImportError, match="--bbox"):
        parse_bbox(text)


def test_without_pyrosm_the_command_says_what_to_install(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "pyrosm", None)
    out = tmp_path / "c.json"
    assert main(["map", "import-osm", str(tmp_path / "x.osm.pbf"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'pip install "uavdqn[osm]"' in err
    assert not out.exists()


def test_bad_arguments_are_refused_before_anything_is_written(tmp_path, capsys):
    out = tmp_path / "c.json"
    out.write_text("keep me")
    assert main(["map", "import-osm", "nowhere.osm.pbf", "--out", str(out), "--bbox", "1,2"]) == 2
    assert main(["map", "import-osm", "nowhere.osm.pbf", "--out", str(out)]) == 2
    assert main(["map", "import-osm", "x.pbf", "--out", str(out), "--start", "1,2,3"]) == 2
    assert main(["map", "import-osm", "x.pbf", "--out", str(tmp_path)]) == 2
    assert main(["map", "import-osm", "x.pbf", "--out", str(out), "--size", "1e7"]) == 2
    assert main(["map", "import-osm", "x.pbf", "--out", str(out), "--start", "2,2,5",
                 "--destination", "2,2,5"]) == 2
    err = capsys.readouterr().err
    assert err.count("uavdqn: error:") == 6 and "at most 3000 m" in err
    assert "within the destination's 3 m radius" in err
    assert out.read_text() == "keep me"


# ---------------------------------------------------------------------- the shipped city


def test_helsinki_loads_without_pyrosm_and_the_autopilot_arrives(monkeypatch, tmp_path,
                                                                 capsys):
    monkeypatch.setitem(sys.modules, "pyrosm", None)
    city = City.preset("helsinki")
    assert city.attribution == ATTRIBUTION
    assert len(city.buildings) >= 450
    assert all(b.footprint is not None for b in city.buildings)
    assert len(city.trees) >= 600
    env = gym.make("uavdqn/PaperCity-v0", city="helsinki")
    obs, _ = env.reset(seed=0)
    image = obs["image"] if isinstance(obs, dict) else obs
    assert image.std() > 5  # it sees the city
    env.close()
    video = tmp_path / "helsinki.gif"
    assert main(["fly", "--city", "helsinki", "--policy", "planner", "--video", str(video)]) == 0
    assert "destination after" in capsys.readouterr().out


def test_helsinki_route_is_blocked_and_planned():
    city = City.preset("helsinki")
    frac, _, _ = sweep(SceneBatch.from_city(city), np.array(city.start.position),
                       np.array(city.destination.position), 0.5)
    assert frac[0] < 1.0  # the straight line hits something
    path = shortest_path(city)
    assert path.reachable and path.length > city.start_to_destination


# ---------------------------------------------------------------------- import (osm extra)


@pytest.fixture(scope="module")
def test_pbf():
    pyrosm = pytest.importorskip("pyrosm", reason="the osm extra (.ci/run installs it)")
    return pyrosm.get_data("test_pbf")


def test_import_of_pyrosm_test_extract(test_pbf, tmp_path, capsys):
    out = tmp_path / "test.json"
    assert main(["map", "import-osm", test_pbf, "--out", str(out), "--size", "600",
                 "--seed", "3"]) == 0
    assert "route:" in capsys.readouterr().out
    doc = json.loads(out.read_text())
    assert doc["format"] == "uavdqn.city/2" and doc["attribution"] == ATTRIBUTION
    city = City.load(out)
    assert city.size[0] == pytest.approx(610.0) and city.size[1] == pytest.approx(610.0)
    assert len(city.buildings) > 50
    assert all(b.footprint is not None and len(b.footprint) >= 3 for b in city.buildings)
    assert shortest_path(city).reachable
    frac, _, _ = sweep(SceneBatch.from_city(city), np.array(city.start.position),
                       np.array(city.destination.position), 0.5)
    assert frac[0] < 1.0


def test_a_vandal_height_tag_is_capped_and_counted(test_pbf, tmp_path, monkeypatch, capsys):
    """One building tagged height=99999 would make a 100 km ceiling and a planner grid of
    gigabytes; it is capped at MAX_HEIGHT and the import says so."""
    import uavdqn.world.osm as osm

    real = osm.building_height
    calls = []

    def vandal(tags):
        calls.append(1)
        return 99999.0 if len(calls) == 1 else real(tags)

    monkeypatch.setattr(osm, "building_height", vandal)
    out = tmp_path / "v.json"
    assert main(["map", "import-osm", test_pbf, "--out", str(out), "--size", "400"]) == 0
    assert "1 heights capped at 150 m" in capsys.readouterr().out
    assert City.load(out).ceiling <= osm.MAX_HEIGHT + 20.0


def test_import_is_deterministic_and_start_destination_can_be_given(test_pbf, tmp_path):
    from uavdqn.world.osm import import_osm

    a, _ = import_osm(test_pbf, size=400, seed=1)
    b, _ = import_osm(test_pbf, size=400, seed=1)
    assert a == b
    start = (6.0, 6.0, 5.0)
    dest = a.destination.position
    c, _ = import_osm(test_pbf, size=400, seed=1, start=start, destination=dest)
    assert c.start.position == start and c.destination.position == dest
    with pytest.raises(OSMImportError, match="--start/--destination"):
        import_osm(test_pbf, size=400, seed=1, start=(-5.0, 6.0, 5.0), destination=dest)


def test_the_local_projection_keeps_distances_to_a_thousandth(test_pbf):
    """Projected distances against geodesic ones (pyproj's Geod), across the extract."""
    from pyproj import Geod, Transformer

    from uavdqn.world.osm import local_crs

    lon0, lat0 = 26.94, 60.53  # near the test extract (Kouvola, Finland)
    to_xy = Transformer.from_crs("EPSG:4326", local_crs(lon0, lat0), always_xy=True)
    rng = np.random.default_rng(0)
    lon = lon0 + rng.uniform(-0.03, 0.03, 40)
    lat = lat0 + rng.uniform(-0.015, 0.015, 40)
    x, y = to_xy.transform(lon, lat)
    geod = Geod(ellps="WGS84")
    worst = 0.0
    for i in range(0, 40, 2):
        _, _, d = geod.inv(lon[i], lat[i], lon[i + 1], lat[i + 1])
        worst = max(worst, abs(math.hypot(x[i] - x[i + 1], y[i] - y[i + 1]) / d - 1))
    assert worst < 1e-3
