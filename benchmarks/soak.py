"""Soak: fly many random steps in ``hard`` random cities and check every step against an
independent geometry check (NumPy distance functions written here, not the Numba kernels).

Two properties, for a spherical UAV of radius r:

- **no pass-through**: every point of a step that did not end in a collision (sampled every
  2 cm along it) keeps at least r - 1 mm from every building, trunk and crown;
- **no collision far from an obstacle**: where a step ends in a collision, its end point lies
  within r + 5 cm of what it reports hitting (a building, a tree, the ground, the ceiling or
  the map's edge).

Under the quadrotor flight model (the default) the UAV does not fly a straight segment: it
follows the path the physics integrated over the control period, and the soak checks that
whole path (its substep points joined by segments, sampled every 2 cm), in gusts of
``--gusts`` m/s so that the paths bend. ``--dynamics kinematic`` soaks the paper's model.

Usage (the figures in docs/benchmarks.md give their commands):

    python benchmarks/soak.py [--steps 1000000] [--uavs 64] [--seed 0]
                              [--dynamics quadrotor|kinematic] [--gusts 2.0]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import uavdqn

SAMPLE = 0.02  # metres between checked points of a step
PASS_TOL = 1e-3
HIT_TOL = 0.05


def _segment_distance_2d(px, pz, ax, az, bx, bz):
    """Distance from points (px, pz) to the segments a-b in a plane (broadcasting)."""
    dx, dz = bx - ax, bz - az
    t = np.clip(((px - ax) * dx + (pz - az) * dz) / np.maximum(dx * dx + dz * dz, 1e-12),
                0.0, 1.0)
    return np.hypot(px - (ax + t * dx), pz - (az + t * dz))


class Solids:
    """A city's buildings and trees as NumPy arrays, read from the ``City`` itself."""

    def __init__(self, city) -> None:
        b = city.buildings
        self.box = np.array([[*o.center, o.size[0] / 2, o.size[1] / 2, o.height] for o in b]) \
            if b else np.zeros((0, 5))
        trees = city.trees
        self.trunk = np.array([[*t.position, t.trunk_radius, t.trunk_height] for t in trees]) \
            if trees else np.zeros((0, 4))
        sph = [t for t in trees if t.crown.shape == "sphere"]
        cone = [t for t in trees if t.crown.shape != "sphere"]
        self.sphere = np.array([[*t.position, t.crown.center_z, t.crown.radius] for t in sph]) \
            if sph else np.zeros((0, 5))
        self.cone = np.array([[*t.position, t.crown.base_z, t.crown.top_z, t.crown.radius]
                              for t in cone]) if cone else np.zeros((0, 5))

    def distances(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(distance to the nearest building, to the nearest tree part) of each point."""
        p = points[:, None, :]
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        inf = np.full(len(points), np.inf)
        build = inf
        if len(self.box):
            bx, by, hx, hy, h = self.box.T
            qx = np.maximum(np.abs(x - bx) - hx, 0.0)
            qy = np.maximum(np.abs(y - by) - hy, 0.0)
            qz = np.maximum(np.maximum(z - h, -z), 0.0)
            build = np.sqrt(qx * qx + qy * qy + qz * qz).min(axis=1)
        tree = inf
        if len(self.trunk):
            tx, ty, r, h = self.trunk.T
            rho = np.hypot(x - tx, y - ty)
            tree = np.hypot(np.maximum(rho - r, 0.0),
                            np.maximum(np.maximum(z - h, -z), 0.0)).min(axis=1)
        if len(self.sphere):
            cx, cy, cz, r = self.sphere.T
            d = np.maximum(np.sqrt((x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2) - r, 0.0)
            tree = np.minimum(tree, d.min(axis=1))
        if len(self.cone):  # the solid cone: the triangle (0, base), (r, base), (0, top) revolved
            cx, cy, base, top, r = self.cone.T
            rho = np.hypot(x - cx, y - cy)
            inside = (z >= base) & (z <= top) & (rho <= r * (top - z) / (top - base))
            d = np.minimum(_segment_distance_2d(rho, z, 0.0, base, r, base),
                           _segment_distance_2d(rho, z, r, base, 0.0, top))
            tree = np.minimum(tree, np.where(inside, 0.0, d).min(axis=1))
        return build, tree


def _sample_path(path: np.ndarray) -> np.ndarray:
    """Points every ``SAMPLE`` metres (at most) along the polyline ``path`` (K, 3)."""
    a, b = path[:-1], path[1:]
    n = (np.linalg.norm(b - a, axis=1) / SAMPLE).astype(np.int64) + 1  # points per segment
    seg = np.repeat(np.arange(len(a)), n)
    t = (np.arange(len(seg)) - np.repeat(np.cumsum(n) - n, n) + 1) / n[seg]
    return np.concatenate([path[:1], a[seg] + t[:, None] * (b[seg] - a[seg])])


def main() -> None:
    """Fly, check, print the counts."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1_000_000, help="UAV steps in all")
    parser.add_argument("--uavs", type=int, default=64, help="UAVs in the batched env")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--dynamics", choices=("quadrotor", "kinematic"), default="quadrotor")
    parser.add_argument("--gusts", type=float, default=2.0,
                        help="wind_gust_std (m/s) for the quadrotor")
    args = parser.parse_args()
    uavdqn.configure_threads()
    flight = {"dynamics": "quadrotor", "wind_gust_std": args.gusts} \
        if args.dynamics == "quadrotor" else {}
    envs = gym.make_vec("uavdqn/RandomCity-v0", num_envs=args.uavs, difficulty="hard",
                        width=8, height=8, max_steps=200, **flight)
    sim = envs.unwrapped._task.sim  # the integrated paths of the last step
    quadrotor = args.dynamics == "quadrotor"
    radius = envs.unwrapped.config.flight.radius
    rng = np.random.default_rng(args.seed)
    _, info = envs.reset(seed=args.seed)
    last = info["position"].copy()
    resetting = np.zeros(args.uavs, dtype=bool)
    steps = passes = far = collisions = 0
    worst_clearance, worst_hit = np.inf, 0.0
    solids: dict[int, tuple[object, Solids]] = {}
    t0 = time.perf_counter()
    while steps < args.steps:
        _, _, term, trunc, info = envs.step(rng.integers(0, 9, args.uavs))
        cities = envs.unwrapped.cities
        for city in cities:
            if id(city) not in solids:
                solids[id(city)] = (city, Solids(city))  # the city is kept: its id stays its
        if len(solids) > 4 * args.uavs:
            alive = {id(c) for c in cities}
            solids = {k: v for k, v in solids.items() if k in alive}
        for i in np.flatnonzero(~resetting):
            steps += 1
            start, end, city = last[i], info["position"][i], cities[i]
            n = max(2, int(np.linalg.norm(end - start) / SAMPLE) + 1)
            event = info["event"][i]
            if quadrotor and not np.allclose(sim.path[i][0], start):
                raise AssertionError(f"UAV {i}'s path does not start where it was")
            if event != "collision":
                if quadrotor and not np.allclose(sim.path[i][-1], end):
                    raise AssertionError(f"UAV {i}'s free path does not end where it is")
                pts = _sample_path(sim.path[i]) if quadrotor else \
                    start + np.linspace(0.0, 1.0, n)[:, None] * (end - start)
                build, tree = solids[id(city)][1].distances(pts)
                clearance = float(min(build.min(), tree.min()))
                worst_clearance = min(worst_clearance, clearance)
                passes += clearance < radius - PASS_TOL
                continue
            collisions += 1
            kind = info["collided_with"][i]
            sx, sy, sz = city.size
            if kind in ("building", "tree"):
                build, tree = solids[id(city)][1].distances(end[None])
                gap = float((build if kind == "building" else tree)[0])
            elif kind == "ground":
                gap = float(end[2])
            elif kind == "ceiling":
                gap = float(sz - end[2])
            else:
                gap = float(min(end[0], end[1], sx - end[0], sy - end[1]))
            worst_hit = max(worst_hit, gap - radius)
            far += gap > radius + HIT_TOL
        last = info["position"].copy()
        resetting = term | trunc
    wall = time.perf_counter() - t0
    print(f"{steps:,} random {args.dynamics} steps in hard cities, {collisions:,} collisions, "
          f"{wall:.0f} s")
    print(f"pass-throughs (a point of a free step closer than r - 1 mm): {passes}")
    print(f"collisions farther than r + 5 cm from what they hit: {far}")
    print(f"smallest clearance of a free step: {worst_clearance:.4f} m (r = {radius} m); "
          f"largest collision gap beyond r: {worst_hit:.4f} m")


if __name__ == "__main__":
    main()
