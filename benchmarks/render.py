"""Camera frames per second: uavdqn's batched ray caster against PyBullet's TinyRenderer.

Both render the same city (the ``paper`` preset by default) from the same camera poses, taken
along the planner's shortest path, at 84x84. uavdqn renders N cameras in one call (gray, the
DQN input); PyBullet renders them one ``getCameraImage`` call at a time with
``ER_TINY_RENDERER`` (its CPU renderer; it always computes RGBA, depth and segmentation).
PyBullet has no cone: cone crowns are 16-sided meshes there.

Figures are medians over repeats; the ratio is taken within this run. ``--city`` takes any
preset or city file, polygon cities (``helsinki``) included. ``--polygon-twin`` also times the
city's polygon twin, in the same run: every box replaced by an L-shaped polygon footprint with
the same bounds (6 corners, 4 triangular prisms), so the building count is equal and the
ratio shows what polygon footprints cost the renderer. Usage:

    python benchmarks/render.py [--city paper] [--repeats 7] [--sizes 1 16 64 256]
    python benchmarks/render.py --polygon-twin --no-pybullet
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

import uavdqn
from uavdqn.render import CameraConfig, Renderer
from uavdqn.viz.viewer import building_mesh
from uavdqn.world import SceneBatch, resolve_city, shortest_path
from uavdqn.world.city import City


def polygon_twin(city: City) -> City:
    """The city with every box building replaced by an L-shaped polygon of the same bounds
    (the quarter at its max-x, max-y corner cut away down to 60% of each side)."""
    doc = city.to_dict()
    doc["format"] = "uavdqn.city/2"
    for b in doc["buildings"]:
        if "center" in b:
            (cx, cy), (w, d) = b.pop("center"), b.pop("size")
            x0, y0, x1, y1 = cx - w / 2, cy - d / 2, cx + w / 2, cy + d / 2
            xm, ym = x0 + 0.6 * w, y0 + 0.6 * d
            b["footprint"] = [[x0, y0], [x1, y0], [x1, ym], [xm, ym], [xm, y1], [x0, y1]]
    doc["name"] = f"{city.name}-polygons"
    return City.from_dict(doc)


def camera_poses(city, n: int) -> tuple[np.ndarray, np.ndarray]:
    """N poses spread along the shortest path, each looking along the path."""
    wp = shortest_path(city).waypoints
    seg = np.linalg.norm(np.diff(wp, axis=0), axis=1)
    s = np.concatenate([[0], np.cumsum(seg)])
    at = np.linspace(0, s[-1] * 0.98, n)
    pos = np.stack([np.interp(at, s, wp[:, k]) for k in range(3)], axis=1)
    ahead = np.stack([np.interp(np.minimum(at + 5, s[-1]), s, wp[:, k]) for k in range(3)], 1)
    d = ahead - pos
    return pos, np.arctan2(d[:, 1], d[:, 0])


def time_uavdqn(scene, pos, yaw, repeats: int) -> float:
    """Median frames/s of one batched render call for all cameras."""
    renderer = Renderer(CameraConfig())
    out = renderer.first_person(scene, pos, yaw)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        renderer.first_person(scene, pos, yaw, out=out)
        times.append(time.perf_counter() - t)
    return len(pos) / statistics.median(times)


def build_pybullet(city):
    """Load the city into a headless PyBullet client; returns the client module and id."""
    import pybullet as p

    cid = p.connect(p.DIRECT)
    # PyBullet draws no visual for GEOM_PLANE, so the ground is a large thin box.
    ground = p.createVisualShape(p.GEOM_BOX, halfExtents=[600, 600, 0.05],
                                 rgbaColor=[0.38, 0.4, 0.35, 1], physicsClientId=cid)
    p.createMultiBody(0, -1, ground, [city.size[0] / 2, city.size[1] / 2, -0.05],
                      physicsClientId=cid)
    for b in city.buildings:
        if b.footprint is not None:
            verts, faces = building_mesh(b)
            vis = p.createVisualShape(p.GEOM_MESH, vertices=verts.tolist(),
                                      indices=faces.ravel().tolist(),
                                      rgbaColor=[0.7, 0.66, 0.6, 1], physicsClientId=cid)
            p.createMultiBody(0, -1, vis, [0, 0, 0], physicsClientId=cid)
            continue
        x0, y0, _, x1, y1, z1 = b.bounds
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[(x1 - x0) / 2, (y1 - y0) / 2, z1 / 2],
                                  rgbaColor=[0.7, 0.66, 0.6, 1], physicsClientId=cid)
        p.createMultiBody(0, -1, vis, [(x0 + x1) / 2, (y0 + y1) / 2, z1 / 2],
                          physicsClientId=cid)
    for t in city.trees:
        x, y = t.position
        trunk = p.createVisualShape(p.GEOM_CYLINDER, radius=t.trunk_radius,
                                    length=t.trunk_height, rgbaColor=[0.4, 0.27, 0.16, 1],
                                    physicsClientId=cid)
        p.createMultiBody(0, -1, trunk, [x, y, t.trunk_height / 2], physicsClientId=cid)
        c = t.crown
        if c.shape == "sphere":
            crown = p.createVisualShape(p.GEOM_SPHERE, radius=c.radius,
                                        rgbaColor=[0.18, 0.5, 0.17, 1], physicsClientId=cid)
            p.createMultiBody(0, -1, crown, [x, y, c.center_z], physicsClientId=cid)
        else:
            k = 16
            ang = np.linspace(0, 2 * math.pi, k, endpoint=False)
            verts = [[0, 0, c.top_z - c.base_z], [0, 0, 0]] + [
                [c.radius * math.cos(a), c.radius * math.sin(a), 0] for a in ang]
            idx = []
            for i in range(k):
                a, b = 2 + i, 2 + (i + 1) % k
                idx += [0, a, b, 1, b, a]
            crown = p.createVisualShape(p.GEOM_MESH, vertices=verts, indices=idx,
                                        rgbaColor=[0.18, 0.5, 0.17, 1], physicsClientId=cid)
            p.createMultiBody(0, -1, crown, [x, y, c.base_z], physicsClientId=cid)
    d = city.destination
    beacon = p.createVisualShape(p.GEOM_SPHERE, radius=d.radius, rgbaColor=[1, 1, 0.5, 1],
                                 physicsClientId=cid)
    p.createMultiBody(0, -1, beacon, list(d.position), physicsClientId=cid)
    return p, cid


def time_pybullet(p, cid, pos, yaw, repeats: int) -> float:
    """Median frames/s of rendering every camera with getCameraImage (TinyRenderer)."""
    proj = p.computeProjectionMatrixFOV(fov=90.0, aspect=1.0, nearVal=0.1, farVal=300.0)
    views = [p.computeViewMatrix(list(pp), [pp[0] + math.cos(y), pp[1] + math.sin(y), pp[2]],
                                 [0, 0, 1]) for pp, y in zip(pos, yaw)]
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        for v in views:
            p.getCameraImage(84, 84, v, proj, renderer=p.ER_TINY_RENDERER, physicsClientId=cid)
        times.append(time.perf_counter() - t)
    return len(pos) / statistics.median(times)


def main() -> None:
    """Print the frames/s table."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--city", default="paper")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 16, 64, 256])
    parser.add_argument("--no-pybullet", action="store_true")
    parser.add_argument("--polygon-twin", action="store_true",
                        help="also time the city with every box an L-shaped polygon")
    args = parser.parse_args()
    city = resolve_city(args.city)
    if args.polygon_twin:
        twin(city, args)
        return
    scene = SceneBatch.from_city(city)
    threads = uavdqn.configure_threads()
    pb = None
    if not args.no_pybullet:
        try:
            pb = build_pybullet(city)
        except ImportError:
            print("pybullet is not installed (pip install pybullet); skipping the baseline")
    print(f"city {city.name}: {len(city.buildings)} buildings, {len(city.trees)} trees; 84x84; "
          f"uavdqn with {threads} threads; medians of {args.repeats} repeats")
    print(f"{'N':>5} {'uavdqn fps':>11} {'1-thread fps':>13} {'pybullet fps':>13} {'ratio':>7}")
    for n in args.sizes:
        pos, yaw = camera_poses(city, n)
        ours = time_uavdqn(scene, pos, yaw, args.repeats)
        uavdqn.configure_threads(1)
        single = time_uavdqn(scene, pos, yaw, args.repeats)
        uavdqn.configure_threads(threads)
        if pb is not None:
            theirs = time_pybullet(*pb, pos, yaw, max(1, min(args.repeats, 3)))
            print(f"{n:>5} {ours:>11.0f} {single:>13.0f} {theirs:>13.0f} {ours / theirs:>6.1f}x")
        else:
            print(f"{n:>5} {ours:>11.0f} {single:>13.0f} {'-':>13} {'-':>7}")


def twin(city: City, args: argparse.Namespace) -> None:
    """Frames/s of the city and of its polygon twin, same poses, interleaved repeats."""
    other = polygon_twin(city)
    scenes = SceneBatch.from_city(city), SceneBatch.from_city(other)
    threads = uavdqn.configure_threads()
    print(f"city {city.name}: {len(city.buildings)} buildings as {len(scenes[0].ptype)} "
          f"primitives; twin {len(other.buildings)} buildings as {len(scenes[1].ptype)}; 84x84;"
          f" {threads} threads; medians of {args.repeats} repeats")
    print(f"{'N':>5} {'boxes fps':>10} {'polygons fps':>13} {'polygons / boxes':>17}")
    for n in args.sizes:
        pos, yaw = camera_poses(city, n)
        box_fps, poly_fps = [], []
        for _ in range(3):  # interleave, so that machine noise hits both alike
            box_fps.append(time_uavdqn(scenes[0], pos, yaw, args.repeats))
            poly_fps.append(time_uavdqn(scenes[1], pos, yaw, args.repeats))
        b, p = statistics.median(box_fps), statistics.median(poly_fps)
        print(f"{n:>5} {b:>10.0f} {p:>13.0f} {p / b:>16.2f}x")


if __name__ == "__main__":
    main()
