"""The uavdqn command."""

from __future__ import annotations

import json

from uavdqn import City
from uavdqn.cli import main


def test_map_generate_then_show(tmp_path, capsys):
    out = tmp_path / "city.json"
    assert main(["map", "generate", "--preset", "medium", "--seed", "3", "--out", str(out)]) == 0
    assert json.loads(out.read_text())["name"] == "medium-3"
    assert "shortest path" in capsys.readouterr().out
    png = tmp_path / "city.png"
    assert main(["map", "show", str(out), "--out", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_demo_flies_the_tiny_city_to_the_destination(tmp_path, capsys):
    assert main(["demo", "--city", "tiny", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "outcome destination" in text
    assert (tmp_path / "map.png").stat().st_size > 10_000
    assert (tmp_path / "views.png").stat().st_size > 10_000


def test_bad_city_file_gives_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    doc = City.preset("tiny").to_dict()
    doc["buildings"][0]["height"] = -3
    bad.write_text(json.dumps(doc))
    assert main(["map", "show", str(bad), "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "buildings[0].height: must be greater than 0" in err
    assert not (tmp_path / "x.png").exists()
