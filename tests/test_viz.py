"""Seeing flights: videos, Gymnasium's RecordVideo, the 3D viewer page in a real browser."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import warnings

import gymnasium as gym
import imageio.v3 as iio
import numpy as np
import pytest

from uavdqn import City
from uavdqn.cli import main
from uavdqn.viz.viewer import city_figure, write_viewer

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def test_gymnasium_record_video_works_on_our_env(tmp_path):
    from gymnasium.wrappers import RecordVideo

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "overwriting existing videos"
        env = RecordVideo(gym.make("uavdqn/TinyCity-v0", render_mode="rgb_array"),
                          str(tmp_path), episode_trigger=lambda e: True, disable_logger=True)
        env.reset(seed=0)
        for _ in range(10):
            *_, terminated, truncated, _ = env.step(1)
            if terminated or truncated:
                break
        env.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert len(videos) == 1
    frames = iio.imread(videos[0], plugin="FFMPEG")
    assert frames.shape[0] >= 4 and frames.shape[1:] == (240, 564, 3)


@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
def test_fly_with_the_planner_writes_a_video_and_a_flights_file(tmp_path, capsys, suffix):
    video = tmp_path / f"flight{suffix}"
    assert main(["fly", "--city", "tiny", "--video", str(video)]) == 0
    assert "destination" in capsys.readouterr().out
    frames = iio.imread(video, plugin="FFMPEG" if suffix == ".mp4" else None)
    assert len(frames) >= 10 and frames[0].std() > 10
    record = json.loads(video.with_suffix(".flights.json").read_text())
    assert record["format"] == "uavdqn.flights/1"
    assert record["flights"][0]["outcome"] == "destination"
    assert City.from_dict(record["flights"][0]["city"]).name == "tiny"


def test_fly_refuses_a_bad_video_name(tmp_path, capsys):
    assert main(["fly", "--city", "tiny", "--video", str(tmp_path / "x.avi")]) == 2
    assert ".mp4 or .gif" in capsys.readouterr().err


def test_viewer_page_is_self_contained(tmp_path):
    out = write_viewer(city_figure(City.preset("paper")), tmp_path / "paper.html")
    html = out.read_text()
    assert "<script src=\"http" not in html and "plotly" in html.lower()
    assert out.stat().st_size > 1_000_000  # plotly.js is inside


def _screenshot(page, png, profile):
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", "--enable-unsafe-swiftshader", f"--user-data-dir={profile}",
           "--enable-logging=stderr", "--v=0", "--window-size=1000,700",
           "--virtual-time-budget=10000", f"--screenshot={png}", page.as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    return proc


@pytest.mark.skipif(CHROMIUM is None and not os.environ.get("CI"),
                    reason="needs Chromium (.ci/run installs Debian's chromium)")
def test_the_viewer_draws_the_city_in_headless_chromium(tmp_path):
    assert CHROMIUM is not None, "CI must have chromium: .ci/run installs it"
    assert main(["fly", "--city", "tiny", "--video", str(tmp_path / "f.gif")]) == 0
    page = tmp_path / "tiny.html"
    assert main(["view", str(tmp_path / "f.flights.json"), "--out", str(page)]) == 0
    png = tmp_path / "shot.png"
    proc = _screenshot(page, png, tmp_path / "profile")
    assert proc.returncode == 0, proc.stderr[-2000:]
    console = [ln for ln in proc.stderr.splitlines() if "CONSOLE" in ln]
    errors = [ln for ln in console if "Uncaught" in ln or "Error" in ln]
    assert not errors, errors
    shot = iio.imread(png)[..., :3].astype(int)
    scene = shot[150:600, 100:900]
    dark = (scene.sum(axis=2) < 150).mean()      # the 14 m building is drawn near black
    ground = ((np.abs(scene - [154, 163, 154]).max(axis=2) < 40)
              & (scene.std(axis=2) < 15)).mean()  # grey-green ground plane
    assert dark > 0.02 and ground > 0.05, (dark, ground)


def test_polygon_buildings_are_drawn_as_their_footprints(tmp_path):
    """The 3D viewer's mesh and the top-down map follow the polygon, not its bounding box."""
    import matplotlib.pyplot as plt

    from reference import polygon_city
    from uavdqn.viz.topdown import plot_city
    from uavdqn.viz.viewer import building_mesh
    from uavdqn.world.polygon import signed_area

    city = polygon_city()
    u = city.buildings[1]  # the U: 8 corners
    verts, faces = building_mesh(u)
    assert len(verts) == 16 and len(faces) == 2 * 8 + 6
    roof = [f for f in faces if all(verts[k, 2] == u.height for k in f)]
    area = sum(signed_area([tuple(verts[k, :2]) for k in f]) for f in roof)
    assert area == pytest.approx(signed_area(u.footprint)) == pytest.approx(20 * 20 - 14 * 10)
    fig = plot_city(city)
    ax = fig.axes[0]
    patches = [p for c in ax.collections for p in getattr(c, "_paths", [])]
    assert any(len(p.vertices) >= 9 for p in patches)  # the U's 8 corners, closed
    fig.savefig(tmp_path / "poly.png")
    plt.close(fig)
