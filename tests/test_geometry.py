"""Geometry kernels against brute-force NumPy references."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reference import camera_rays, inside_polygon, polygon_city, ray_depth_reference, sample_surface
from uavdqn import City
from uavdqn.render import CameraConfig, Renderer, lens_columns
from uavdqn.world import SceneBatch, generate_city
from uavdqn.world.geometry import city_primitives, distances_to_obstacles
from uavdqn.world.polygon import triangulate
from uavdqn.world.sweep import HIT_NONE, sweep


def _cameras(city: City, rng: np.random.Generator, n: int):
    """Random free camera poses in ``city``."""
    ptype, params, _, _ = city_primitives(city)
    out = []
    while len(out) < n:
        p = rng.uniform([1, 1, 0.5], [city.size[0] - 1, city.size[1] - 1, city.ceiling * 0.6])
        if distances_to_obstacles(ptype, params, p[None])[0] > 0.3:
            out.append((p, rng.uniform(-math.pi, math.pi), rng.uniform(-0.6, 0.4)))
    return out


def _city(name: str, seed: int) -> City:
    if name == "polygons":
        return polygon_city()
    if name in ("hard", "easy"):
        return generate_city(name, seed=seed)
    return City.preset(name)


@pytest.mark.parametrize("lens", [("pinhole", 100.0), ("cylindrical", 240.0)],
                         ids=["pinhole-100", "cylindrical-240"])
@pytest.mark.parametrize("level", [True, False], ids=["level-column-kernel", "pitched-ray-kernel"])
@pytest.mark.parametrize("name", ["tiny", "paper", "hard", "polygons"])
def test_depth_images_match_brute_force_to_a_centimetre(name, level, lens, rng):
    city = _city(name, seed=5)
    scene = SceneBatch.from_city(city)
    projection, fov = lens
    cam = CameraConfig(width=48, height=40, fov_deg=fov, projection=projection)
    renderer = Renderer(cam)
    poses = _cameras(city, rng, 6)
    pos = np.array([p for p, _, _ in poses])
    yaw = np.array([y for _, y, _ in poses])
    pitch = np.zeros(len(poses)) if level else np.array([t for _, _, t in poses])
    depth = renderer.render(scene, pos, yaw, pitch, mode="depth")[..., 0]
    half = math.radians(cam.fov_deg) / 2
    centre = math.tan(half) if projection == "pinhole" else half
    beacon_angle = cam.beacon_min_pixels * centre / cam.width
    for k in range(len(poses)):
        dirs = camera_rays(pos[k], yaw[k], pitch[k], cam.width, cam.height, cam.fov_deg,
                           projection)
        ref = ray_depth_reference(city, np.repeat(pos[k][None], len(dirs), 0), dirs, cam.far,
                                  beacon_angle).reshape(cam.height, cam.width)
        err = np.abs(depth[k] - ref)
        assert err.max() < 0.01, f"camera {k}: max depth error {err.max():.4f} m"


def test_both_kernels_give_the_same_pictures(paper, rng):
    """The column kernel (level cameras) and the per-ray kernel agree pixel for pixel."""
    from uavdqn.render.raycast import MODE_GRAY, render_batch, render_level

    scene = SceneBatch.from_city(paper)
    poses = _cameras(paper, rng, 8)
    pos = np.ascontiguousarray([p for p, _, _ in poses])
    yaw = np.array([y for _, y, _ in poses])
    col_dir, tan_v, beacon_angle = lens_columns(CameraConfig())
    args = (col_dir, tan_v, MODE_GRAY, 300.0, beacon_angle, scene.ptype, scene.params,
            scene.kind, scene.tint, scene.bounds, scene.dest, scene.max_height, scene.grid_cell,
            scene.grid_n, scene.cell_offset, scene.cell_start, scene.cell_items,
            scene.cell_max_height)
    scene_of = np.zeros(len(pos), np.int64)
    markers = np.zeros((len(pos), 4))
    a = np.empty((len(pos), 84, 84, 1), np.uint8)
    b = np.empty_like(a)
    depth = np.empty((len(pos), 1, 1), np.float32)
    render_level(pos, yaw, scene_of, markers, *args, a, depth)
    render_batch(pos, yaw, np.zeros(len(pos)), scene_of, markers, *args, b, depth)
    assert (np.abs(a.astype(int) - b.astype(int)) > 1).mean() < 1e-3


def test_a_level_camera_renders_the_same_alone_and_in_a_batch(rng):
    """The column kernel reuses its scratch arrays from one column to the next, across
    cameras and cities: a camera's picture does not depend on which cameras share its call."""
    cities = [generate_city("hard", seed=3), City.preset("paper"), generate_city("easy", seed=4)]
    scene = SceneBatch.from_cities(cities)
    renderer = Renderer(CameraConfig(width=42, height=42, fov_deg=180, projection="cylindrical"))
    scene_of = np.repeat(np.arange(3), 4)
    pos = np.array([p for k in range(3) for p, _, _ in _cameras(cities[k], rng, 4)])
    yaw = rng.uniform(-math.pi, math.pi, len(pos))
    for mode in ("depth", "gray"):
        together = renderer.render(scene, pos, yaw, scene_of=scene_of, mode=mode)
        for k in range(len(pos)):
            alone = renderer.render(scene, pos[k:k + 1], yaw[k:k + 1],
                                    scene_of=scene_of[k:k + 1], mode=mode)
            np.testing.assert_array_equal(alone[0], together[k], err_msg=f"{mode} camera {k}")


def _bounds_numpy(renderer: Renderer, size, positions, yaws) -> np.ndarray:
    """``Renderer.bounds_depth`` as it was written in NumPy before its kernel."""
    col_dir, tan_v, _ = renderer._lens
    c, h = col_dir[:, 0], col_dir[:, 1]
    length = np.sqrt(c * c + h * h)
    cy, sy = np.cos(yaws)[:, None], np.sin(yaws)[:, None]
    hx, hy = (c * cy + h * sy) / length, (c * sy - h * cy) / length
    with np.errstate(divide="ignore", invalid="ignore"):
        ux = np.where(hx > 0, (size[:, :1] - positions[:, :1]) / hx,
                      np.where(hx < 0, -positions[:, :1] / hx, np.inf))
        uy = np.where(hy > 0, (size[:, 1:2] - positions[:, 1:2]) / hy,
                      np.where(hy < 0, -positions[:, 1:2] / hy, np.inf))
    u_edge = np.maximum(np.minimum(ux, uy), 0.0)
    rows = renderer.camera.height
    slope = (1.0 - 2.0 * (np.arange(rows) + 0.5) / rows)[:, None] * tan_v / length
    headroom = (size[:, 2] - positions[:, 2])[:, None, None]
    with np.errstate(divide="ignore"):
        u_ceiling = np.where(slope > 0, np.maximum(headroom, 0.0) / slope, np.inf)
    u = np.minimum(u_edge[:, None, :], u_ceiling)
    return np.minimum(u * np.sqrt(1.0 + slope * slope), renderer.camera.far)


@pytest.mark.parametrize("lens", [("pinhole", 100.0), ("cylindrical", 180.0)])
def test_map_edges_and_ceiling_are_where_each_pixels_ray_meets_them(lens, rng):
    """``visible_bounds``: the distance along each pixel's ray to the map's edge walls and its
    ceiling, against the unit rays' brute-force intersection, and float for float what the
    NumPy expressions before the kernel gave (so recorded episodes fly the same)."""
    cam = CameraConfig(width=36, height=30, fov_deg=lens[1], projection=lens[0], far=60.0)
    renderer, city = Renderer(cam), City.preset("tiny")
    scene = SceneBatch.from_city(city)
    pos = rng.uniform([0.5, 0.5, 0.5], [city.size[0] - 0.5, city.size[1] - 0.5,
                                        city.ceiling - 0.5], size=(8, 3))
    pos[0, :2] = 0.0  # on the edge walls' corner
    yaws = rng.uniform(-math.pi, math.pi, size=8)
    yaws[1] = 0.0
    got = renderer.bounds_depth(scene, pos, yaws)
    np.testing.assert_array_equal(got, _bounds_numpy(renderer, scene.bounds[[0] * 8], pos, yaws))
    bounds = np.array([city.size[0], city.size[1], city.ceiling])
    for k in range(8):
        d = camera_rays(pos[k], yaws[k], 0.0, cam.width, cam.height, cam.fov_deg, lens[0])
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(d > 0, (bounds - pos[k]) / d, np.where(d < 0, -pos[k] / d, np.inf))
        t[:, 2] = np.where(d[:, 2] > 0, t[:, 2], np.inf)  # no floor wall: the ground is drawn
        ref = np.minimum(np.maximum(t.min(axis=1), 0.0), cam.far).reshape(cam.height, cam.width)
        np.testing.assert_allclose(got[k], ref, rtol=1e-9, atol=1e-9)


def test_camera_lens_is_validated_with_a_hint():
    """A pinhole lens cannot reach 180 degrees; the message says what can."""
    with pytest.raises(ValueError, match="cylindrical"):
        CameraConfig(fov_deg=200.0)
    with pytest.raises(ValueError, match="projection must be one of"):
        CameraConfig(projection="fisheye")
    with pytest.raises(ValueError, match=r"10\.\.360"):
        CameraConfig(fov_deg=400.0, projection="cylindrical")
    assert CameraConfig(fov_deg=360.0, projection="cylindrical").fov_deg == 360.0


def test_cylindrical_panorama_sees_behind_and_columns_are_even():
    """A 360-degree cylindrical camera sees what lies behind a pinhole camera, and its
    columns are evenly spaced in azimuth (equal angle between neighbours)."""
    col_dir, _, _ = lens_columns(CameraConfig(width=36, fov_deg=360.0,
                                              projection="cylindrical"))
    azimuth = np.unwrap(np.arctan2(col_dir[:, 1], col_dir[:, 0]))
    assert np.allclose(np.diff(azimuth), 2 * np.pi / 36)
    assert col_dir[0, 0] < -0.99 and col_dir[-1, 0] < -0.99  # the edge columns look backwards


def test_depth_sees_obstacles_not_only_ground(paper):
    """Guard against a reference and kernel that both see nothing."""
    scene = SceneBatch.from_city(paper)
    start = np.array([paper.start.position])
    depth = Renderer(CameraConfig(width=32, height=32)).render(
        scene, start, np.array([math.radians(paper.start.yaw_deg)]), mode="depth")
    assert (depth < 150).mean() > 0.3


@pytest.mark.parametrize("name", ["tiny", "easy", "polygons"])
def test_point_distances_match_sampled_surfaces(name, rng):
    city = _city(name, seed=2)
    ptype, params, _, _ = city_primitives(city)
    surface = sample_surface(city, spacing=0.08)
    pts = rng.uniform([0, 0, 0], list(city.size), size=(300, 3))
    d = distances_to_obstacles(ptype, params, pts)
    outside = d > 0.1
    assert outside.sum() >= 60
    for p, dk in zip(pts[outside][:60], d[outside][:60]):
        brute = np.sqrt(((surface - p) ** 2).sum(axis=1)).min()
        assert abs(brute - dk) < 0.08, f"{p}: kernel {dk:.3f} vs sampled {brute:.3f}"


def test_polygon_prisms_contain_exactly_the_points_inside_their_footprints(rng):
    """Sign of the distance against an even-odd point-in-polygon test, concave corners too."""
    city = polygon_city()
    ptype, params, _, _ = city_primitives(city)
    pts = rng.uniform([0, 0, 0], list(city.size), size=(20000, 3))
    inside = np.zeros(len(pts), bool)
    for b in city.buildings:
        ring = b.corners
        inside |= inside_polygon(pts[:, 0], pts[:, 1], ring) & (pts[:, 2] <= b.height)
    for t in city.trees:  # trees are boxes' and cones' business elsewhere: leave them out
        near = np.hypot(pts[:, 0] - t.position[0], pts[:, 1] - t.position[1]) < 2.5
        pts, inside = pts[~near], inside[~near]
    d = distances_to_obstacles(ptype, params, pts)
    assert inside.sum() > 1000
    assert np.array_equal(d <= 0, inside) or np.abs(d[(d <= 0) != inside]).max() < 1e-9


def _clearance_along(city: City, p0, p1, radius, n=4000):
    ptype, params, _, _ = city_primitives(city)
    s = np.linspace(0, 1, n)[:, None]
    pts = p0 + s * (p1 - p0)
    obst = distances_to_obstacles(ptype, params, pts)
    walls = np.minimum.reduce([pts[:, 2], city.ceiling - pts[:, 2], pts[:, 0],
                               city.size[0] - pts[:, 0], pts[:, 1], city.size[1] - pts[:, 1]])
    return np.minimum(obst, walls) - radius, s[:, 0]


def test_sweep_agrees_with_fine_sampling(rng):
    city = generate_city("hard", seed=3)
    scene = SceneBatch.from_city(city)
    radius = 0.5
    ptype, params, _, _ = city_primitives(city)
    checked = collided = 0
    while checked < 150:
        p0 = rng.uniform([1, 1, 1], [city.size[0] - 1, city.size[1] - 1, 30])
        if distances_to_obstacles(ptype, params, p0[None])[0] < radius + 0.05:
            continue
        p1 = p0 + rng.normal(size=3) * 6
        frac, hit, _ = sweep(scene, p0, p1, radius)
        clear, s = _clearance_along(city, p0, p1, radius)
        if clear[0] < 0:
            continue
        checked += 1
        if clear.min() < -0.01:
            collided += 1
            assert hit[0] != HIT_NONE, "missed a penetration deeper than the march floor"
            first_contact = s[np.argmax(clear < 0)]
            assert frac[0] <= first_contact + 1e-9
        if clear.min() > 0:
            assert hit[0] == HIT_NONE and frac[0] == 1.0
        stop = p0 + frac[0] * (p1 - p0)
        assert _clearance_along(city, stop, stop, radius, n=1)[0][0] >= -1e-9
    assert collided > 10, "the random segments should hit things often enough to test"



def _object_bounds(city: City) -> list[tuple[float, ...]]:
    """Each building's, trunk's and crown's bounds, from the city's own fields, in the order
    of :func:`city_primitives` (a polygon building: each triangle of its footprint's)."""
    out = []
    for b in city.buildings:
        if b.footprint is None:
            out.append(tuple(b.bounds))
            continue
        for tri in triangulate(b.footprint):
            xs, ys = [p[0] for p in tri], [p[1] for p in tri]
            out.append((min(xs), min(ys), 0.0, max(xs), max(ys), b.height))
    for t in city.trees:
        (x, y), r, c = t.position, t.trunk_radius, t.crown
        out.append((x - r, y - r, 0.0, x + r, y + r, t.trunk_height))
        if c.shape == "sphere":
            out.append((x - c.radius, y - c.radius, c.center_z - c.radius, x + c.radius,
                        y + c.radius, c.center_z + c.radius))
        else:
            out.append((x - c.radius, y - c.radius, c.base_z, x + c.radius, y + c.radius,
                        c.top_z))
    return out


@pytest.mark.parametrize("name", ["paper", "hard", "polygons"])
def test_scene_grid_lists_every_overlapping_primitive_in_order(name):
    """The compiled bounds are the objects' own, and each grid cell lists, in primitive order,
    exactly the primitives whose bounds overlap it (the edge cells reach past the map) and
    holds their tallest point: what a ray walking the grid tests is all it must test."""
    city = _city(name, seed=3)
    scene = SceneBatch.from_city(city)
    np.testing.assert_allclose(scene.aabb, np.array(_object_bounds(city)), atol=1e-12)
    cell = scene.grid_cell[0]
    nx, ny = scene.grid_n[0]
    for iy in range(ny):
        for ix in range(nx):
            x0 = ix * cell if ix > 0 else -np.inf
            x1 = (ix + 1) * cell if ix < nx - 1 else np.inf
            y0 = iy * cell if iy > 0 else -np.inf
            y1 = (iy + 1) * cell if iy < ny - 1 else np.inf
            overlap = [i for i, b in enumerate(scene.aabb)
                       if b[0] < x1 and b[3] >= x0 and b[1] < y1 and b[4] >= y0]
            c = iy * nx + ix
            assert scene.cell_items[scene.cell_start[c]:scene.cell_start[c + 1]].tolist() \
                == overlap
            assert scene.cell_max_height[c] == max((scene.aabb[i, 5] for i in overlap),
                                                   default=0.0)
