"""The flight task shared by the single and the batched environment (the paper's ALE wrap).

A :class:`CityTask` holds N episode slots: each slot's random generator, its current city and
route, the batched :class:`~uavdqn.sim.FlightSim`, and the renderer. The single env is the case
N = 1, so both faces produce the same observations, rewards and infos from the same seeds.

Slot i draws everything (random cities, random routes, noise) from its own generator only, which
is what makes a batch of N equal to N single envs seeded alike.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import numba
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding

from uavdqn.envs.config import DEPTH_BYTES, VELOCITY_CLIP, EnvConfig
from uavdqn.envs.prefetch import CityPrefetcher, build
from uavdqn.envs.sensors import SensorErrors
from uavdqn.errors import GenerationError
from uavdqn.render.camera import CameraConfig, ChaseConfig, Renderer, chase_poses
from uavdqn.render.compose import side_by_side
from uavdqn.sim.actions import NUM_ACTIONS
from uavdqn.sim.core import FlightSim, StepResult
from uavdqn.sim.dynamics import draw_conditions
from uavdqn.sim.reward import (
    EVENT_COLLISION,
    EVENT_DESTINATION,
    EVENT_NAMES,
    classify_steps,
    rewards_for,
)
from uavdqn.world.city import City
from uavdqn.world.generator import DIFFICULTIES, CitySpec, generate_city
from uavdqn.world.geometry import obstacle_clearance
from uavdqn.world.planner import cost_to_go, shortest_path
from uavdqn.world.presets import resolve_city
from uavdqn.world.scene import SceneArena, SceneBatch
from uavdqn.world.sweep import HIT_NAMES, sweep


def nearness_bytes(depth: np.ndarray, depth_range: float) -> np.ndarray:
    """Depth (m) as uint8 nearness: 255 at the camera, 0 at ``depth_range`` and beyond."""
    return unit_bytes(np.clip(1.0 - depth / depth_range, 0.0, 1.0))


def inverse_depth_bytes(depth: np.ndarray, scale: float) -> np.ndarray:
    """Depth (m) as uint8 inverse depth: 255 at ``scale`` and nearer, ``255 * scale / depth``
    beyond (with scale 2: 82 levels per metre at 2.5 m, under 1 per metre at 25 m)."""
    return unit_bytes(np.minimum(scale / np.maximum(depth, 1e-6), 1.0))


def unit_bytes(unit: np.ndarray) -> np.ndarray:
    """Values in [0, 1] as uint8, rounded to the nearest of 0..255."""
    return (unit * 255.0 + 0.5).astype(np.uint8)


def check_route(city: City, radius: float) -> None:
    """Refuse, at ``make()``, a fixed route no UAV of ``radius`` can fly: a start closer to an
    obstacle than the radius, a start inside the destination, or a destination the planner
    cannot reach."""
    clearance, index, kind = obstacle_clearance(city, city.start.position)
    if clearance < radius:
        label = "buildings" if kind == "building" else "trees"
        raise ValueError(f"city {city.name!r}: the start {list(city.start.position)} is "
                         f"{max(clearance, 0.0):.2f} m from {label}[{index}], closer than the "
                         f"UAV's radius {radius:g} m; move the start or lower uav_radius")
    gap = float(np.linalg.norm(np.subtract(city.start.position, city.destination.position)))
    if gap <= city.destination.radius:
        raise ValueError(f"city {city.name!r}: the start lies inside the destination (radius "
                         f"{city.destination.radius:g} m); move one of them")
    if not shortest_path(city, radius).reachable:
        raise ValueError(f"city {city.name!r}: the planner finds no path from the start to the "
                         f"destination for a UAV of radius {radius:g} m; open a way or move "
                         "the destination")


_POOL: tuple[ThreadPoolExecutor, int] | None = None


def _thread_pool(threads: int) -> ThreadPoolExecutor:
    """The process's pool for preparing cities, kept between resets (starting threads costs
    more than a small city), made anew for another thread count and in a forked child."""
    global _POOL
    if _POOL is None or _POOL[1] != threads:
        if _POOL is not None:
            _POOL[0].shutdown(wait=False)
        _POOL = (ThreadPoolExecutor(threads, thread_name_prefix="uavdqn-city"), threads)
    return _POOL[0]


def _forget_pool() -> None:
    global _POOL
    _POOL = None


os.register_at_fork(after_in_child=_forget_pool)


class CityTask:
    """N episodes of flying from a start to a destination in a city, stepped together."""

    def __init__(self, num: int, config: EnvConfig) -> None:
        self.num = num
        self.config = config
        self.renderer = Renderer(config.lens)
        self.viewer = Renderer(CameraConfig(width=config.render_width,
                                            height=config.render_height))
        self.chase = ChaseConfig()
        self.base_city = None if config.difficulty else resolve_city(config.city)
        if self.base_city is not None and config.route == "fixed":
            check_route(self.base_city, config.flight.radius)
        self.rngs = [seeding.np_random()[0] for _ in range(num)]
        self.cities: list[City | None] = [self.base_city] * num
        self._arena = SceneArena()  # the scenes of the slots' cities, for the kernels
        self._route_spec = self._make_route_spec()
        self._builder = self._make_builder()
        first = self.base_city or generate_city(config.difficulty, seed=0)
        self.sim = FlightSim(num, SceneBatch.from_city(first), config.flight, config.reward)
        self.path_length = np.zeros(num)
        self._path_cost = np.zeros(num)  # planner cost-to-go at the UAV (progress="path")
        self._paths: dict[int, tuple[City, tuple[np.ndarray, np.ndarray] | None]] = {}
        # the last action_memory actions of each slot, newest first; -1 before the first steps
        self.last_actions = np.full((num, config.action_memory), -1, dtype=np.int64)
        # each slot's positions, newest first, as far back as the trail's longest step count
        self.past = np.zeros((num, max(config.trail, default=0) + 1, 3))
        self.sensors = SensorErrors(num, config.depth_noise, config.pixel_dropout,
                                    config.gps_noise_std, config.odometry_drift,
                                    config.velocity_noise_std, config.flight.control_period)
        self.observation_space = self._observation_space()
        self._prefetch: CityPrefetcher | None = None  # started at the first reset

    def close(self) -> None:
        """Stop the city workers, if any (``city_workers``)."""
        if self._prefetch is not None:
            self._prefetch.close()
            self._prefetch = None

    # ------------------------------------------------------------------ set-up
    def _make_route_spec(self) -> CitySpec | None:
        cfg = self.config
        if cfg.difficulty is not None or cfg.route == "fixed":
            return None
        city = self.base_city
        assert city is not None
        return replace(DIFFICULTIES["medium"], size=city.size,
                       destination_radius=city.destination.radius, uav_radius=cfg.flight.radius,
                       altitude=(2.5, min(12.0, city.ceiling - 2.0)), min_separation=0.35)

    def _observation_space(self) -> spaces.Space:
        cfg = self.config
        shape = (cfg.lens.height, cfg.lens.width, 3 if cfg.observation == "rgb" else 1)
        if cfg.observation == "depth":
            image = spaces.Box(0.0, self.renderer.camera.far, shape, np.float32)
        else:
            image = spaces.Box(0, 255, shape, np.uint8)
        if not cfg.goal_vector:
            return image
        low, high = cfg.goal_bounds()
        goal = spaces.Box(np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32)
        return spaces.Dict({"image": image, "goal": goal})

    # ------------------------------------------------------------------ episodes
    def city(self, i: int) -> City:
        """Slot i's current city; a ``ResetNeeded`` error before the first reset draws one."""
        city = self.cities[i]
        if city is None:
            raise ResetNeeded("this env draws a new city every episode and has none before "
                              "reset(); call env.reset() first")
        return city

    def _prepare_city(self, i: int) -> City:
        """Slot i's next city (or route of the fixed city), with its cost-to-go field expanded
        as far as the start when the rewards follow it.

        The planner's kernels release the GIL, so :meth:`reset` prepares the cities of several
        slots in threads (as many as Numba's thread count) when more than one slot resets.
        """
        cfg = self.config
        if self._builder is None:  # the fixed city and route
            assert self.base_city is not None
            if cfg.progress == "path":
                cost_to_go(self.base_city, cfg.flight.radius)(
                    np.asarray(self.base_city.start.position))
            return self.base_city
        city = build(self._builder, self.rngs[i])
        if city is None:
            raise GenerationError(f"could not draw a random route in city {self.base_city.name!r}; "
                                  "use route='fixed' or a less crowded city")
        return city

    def _make_builder(self) -> tuple | None:
        """What a reset builds, in this process or in the city workers
        (:func:`~uavdqn.envs.prefetch.build`), or None when each episode flies the same city
        and route."""
        cfg = self.config
        path = cfg.progress == "path"
        if cfg.difficulty is not None:
            return ("city", cfg.difficulty, cfg.flight.radius, path)
        if self._route_spec is not None:
            return ("route", self.base_city, self._route_spec, cfg.flight.radius, path)
        return None

    def _sync_scene(self) -> None:
        """Point each slot at its city's scene in the batch, adding the new cities' scenes."""
        self.sim.scene_of[:] = self._arena.place(self.cities)  # type: ignore[arg-type]
        if self.sim.scene is not self._arena.batch:
            self.sim.set_scene(self._arena.batch)

    def reset(self, indices: np.ndarray, rngs: list[np.random.Generator | None] | None = None
              ) -> None:
        """Start new episodes in slots ``indices``, re-seeding where ``rngs`` gives one."""
        cfg = self.config
        indices = np.asarray(indices, dtype=np.int64)
        for k, i in enumerate(indices):
            if rngs is not None and rngs[k] is not None:
                self.rngs[i] = rngs[k]
        ahead = self._prefetch
        taken = [ahead.take(i, self.rngs[i]) if ahead else None for i in indices]
        build = [i for i, city in zip(indices, taken) if city is None]
        threads = min(len(build), numba.get_num_threads())
        if threads > 1:  # each slot draws from its own generator: any order gives one answer
            built = iter(list(_thread_pool(threads).map(self._prepare_city, build)))
        else:
            built = iter([self._prepare_city(i) for i in build])
        for i, city in zip(indices, taken):
            self.cities[i] = city if city is not None else next(built)
        self._sync_scene()
        if cfg.flight.dynamics == "quadrotor":
            drawn = [draw_conditions(cfg.flight, self.rngs[i]) for i in indices]
            self.sim.set_conditions(indices, np.array([d[0] for d in drawn]),
                                    np.array([d[1] for d in drawn]),
                                    np.array([d[2] for d in drawn]))
        starts = [self._start_pose(i) for i in indices]
        self.sim.reset(indices, [p for p, _ in starts], [y for _, y in starts])
        self.path_length[indices] = 0.0
        self.last_actions[indices] = -1
        self.sensors.reset(indices, self.rngs)
        self.past[indices] = self.sim.position[indices, None, :]
        if cfg.progress == "path":
            self._path_cost[indices] = self._cost_here(indices)
        if cfg.city_workers and self._builder is not None:
            if self._prefetch is None:
                self._prefetch = CityPrefetcher(cfg.city_workers, self._builder)
            for i in indices:  # every draw of this reset is done: the next city's starts here
                self._prefetch.submit(int(i), self.rngs[i])

    def _start_pose(self, i: int) -> tuple[np.ndarray, float]:
        """Slot i's start position and yaw (rad): the city's start, or a point of the planner's
        path (``start_on_path``), jittered if configured.

        Draws come from slot i's own generator (so batches equal single envs), and only for the
        options that are on (so the default draws nothing and stays the paper's fixed start).
        """
        cfg = self.config
        city = self.cities[i]
        assert city is not None
        position = np.asarray(city.start.position, dtype=np.float64)
        yaw = math.radians(city.start.yaw_deg)
        rng = self.rngs[i]
        if cfg.start_on_path > 0 and rng.uniform() < cfg.start_on_path:
            position, yaw = self._point_on_path(city, rng)
        if cfg.yaw_jitter_deg > 0:
            yaw += math.radians(rng.uniform(-cfg.yaw_jitter_deg, cfg.yaw_jitter_deg))
        if cfg.start_jitter > 0:
            scene = self.sim.scene
            for _ in range(20):
                r = cfg.start_jitter * math.sqrt(rng.uniform())
                a = rng.uniform(0.0, 2 * math.pi)
                candidate = position + np.array([r * math.cos(a), r * math.sin(a), 0.0])
                frac, _, _ = sweep(scene, position, candidate, cfg.flight.radius,
                                   self.sim.scene_of[i:i + 1])
                if frac[0] >= 1.0:
                    return candidate, yaw
        return position, yaw

    def _point_on_path(self, city: City, rng: np.random.Generator) -> tuple[np.ndarray, float]:
        """A uniformly drawn point of ``city``'s shortest path, short of the destination, and
        the heading along the path there (the path of a fixed city is planned once)."""
        key = id(city)  # the cache holds the city too, so its id is not reused meanwhile
        if key not in self._paths:
            if len(self._paths) > 64:
                self._paths.clear()
            planned = shortest_path(city, self.config.flight.radius)
            waypoints = planned.waypoints
            arc = None
            if planned.reachable and len(waypoints) >= 2:
                lengths = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
                arc = (waypoints, np.concatenate([[0.0], np.cumsum(lengths)]))
            self._paths[key] = (city, arc)
        arc = self._paths[key][1]
        if arc is None:
            return np.asarray(city.start.position, dtype=np.float64), \
                math.radians(city.start.yaw_deg)
        waypoints, cum = arc
        # stop short of the destination sphere: a start inside it would end the episode at once
        s = rng.uniform(0.0, max(0.0, cum[-1] - city.destination.radius - 1.0))
        k = min(int(np.searchsorted(cum, s, side="right")) - 1, len(waypoints) - 2)
        seg = waypoints[k + 1] - waypoints[k]
        point = waypoints[k] + seg * ((s - cum[k]) / max(cum[k + 1] - cum[k], 1e-9))
        return point.astype(np.float64), math.atan2(seg[1], seg[0])

    def step(self, actions: np.ndarray, active: np.ndarray | None = None
             ) -> tuple[StepResult, np.ndarray]:
        """Step the active slots; returns the sim's result and the truncation flags."""
        cfg = self.config
        rngs = self.rngs if self.sim.flight.stochastic else None
        result = self.sim.step(actions, rngs, active)
        self.path_length += result.travelled
        if cfg.action_memory:  # shift in the new action at the front of the stepped slots
            moved = slice(None) if active is None else active
            self.last_actions[moved] = np.concatenate(
                [np.asarray(actions)[moved, None], self.last_actions[moved, :-1]], axis=1)
        self.sensors.step(np.ones(self.num, bool) if active is None else active, self.rngs,
                          result.travelled)
        if cfg.trail:  # the odometry's estimates of where the UAV was
            moved = slice(None) if active is None else active
            here = self.sim.position[moved] + self.sensors.odometry_error[moved]
            self.past[moved] = np.concatenate([here[:, None, :], self.past[moved, :-1]], axis=1)
        if cfg.progress == "path":
            self._score_path_progress(result, active)
        limit = cfg.max_steps if cfg.max_steps is not None else np.iinfo(np.int64).max
        truncated = (self.sim.steps >= limit) & ~result.terminated
        if active is not None:
            truncated &= active
        return result, truncated

    def _cost_here(self, indices: np.ndarray) -> np.ndarray:
        """The planner's remaining path length (m) from the UAVs of slots ``indices``, one
        lookup per city (a fixed city's slots share one)."""
        out = np.empty(len(indices))
        radius = self.config.flight.radius
        cities = [self.cities[i] for i in indices]
        positions = self.sim.position[indices]
        groups: dict[int, list[int]] = {}
        for k, city in enumerate(cities):
            groups.setdefault(id(city), []).append(k)
        for ks in groups.values():
            field = cost_to_go(cities[ks[0]], radius)  # type: ignore[arg-type]
            if len(ks) == 1:  # a city of its own (a slice, not a copy: most lookups)
                out[ks[0]:ks[0] + 1] = field(positions[ks[0]:ks[0] + 1])
            else:
                out[ks] = field(positions[ks])
        return out

    def _score_path_progress(self, result: StepResult, active: np.ndarray | None) -> None:
        """Re-score closer/farther/idle steps by the change of the planner's cost-to-go.

        Collisions and arrivals keep their events; a step whose cost is not finite before or
        after (the UAV inside the clearance the grid keeps from walls) keeps the straight
        distance's verdict.
        """
        idx = np.arange(self.num) if active is None else np.flatnonzero(active)
        if len(idx) == 0:
            return
        before = self._path_cost[idx]
        after = self._cost_here(idx)
        self._path_cost[idx] = after
        events = result.events[idx]
        finite = np.isfinite(before) & np.isfinite(after)
        before, after = np.where(finite, before, 0.0), np.where(finite, after, 0.0)
        rescored = classify_steps(before, after, events == EVENT_COLLISION,
                                  events == EVENT_DESTINATION, self.sim.reward.idle_tolerance)
        result.events[idx] = np.where(finite, rescored, events)
        rewards = rewards_for(rescored, self.sim.reward, before, after,
                              self.sim.flight.step_length)
        result.rewards[idx] = np.where(finite, rewards, result.rewards[idx])

    # ------------------------------------------------------------------ outputs
    def observe(self) -> np.ndarray | dict[str, np.ndarray]:
        """Observations of all N slots (batched)."""
        sim, cfg = self.sim, self.config
        mode = "depth" if cfg.observation in DEPTH_BYTES else cfg.observation
        if cfg.camera == "first_person":
            image = self.renderer.first_person(sim.scene, sim.position, sim.yaw, sim.scene_of,
                                               mode)
        else:
            cams, markers = chase_poses(sim.scene, sim.position, sim.yaw, sim.scene_of,
                                        self.chase)
            pitch = np.full(self.num, math.radians(self.chase.pitch_deg))
            image = self.renderer.render(sim.scene, cams, sim.yaw, pitch, sim.scene_of,
                                         mode, markers)
        if cfg.visible_bounds and mode == "depth" and cfg.camera == "first_person":
            walls = self.renderer.bounds_depth(sim.scene, sim.position, sim.yaw, sim.scene_of)
            image = np.minimum(image, walls[..., None].astype(np.float32))
        if self.sensors.image and mode == "depth":
            image = self.sensors.depth(image, self.renderer.camera.far, self.rngs)
        if cfg.observation == "nearness":
            image = nearness_bytes(image, cfg.nearness_range)
        elif cfg.observation == "inverse_depth":
            image = inverse_depth_bytes(image, cfg.inverse_depth_scale)
        if not cfg.goal_vector:
            return image
        return {"image": image, "goal": self.goal_vectors()}

    def goal_vectors(self) -> np.ndarray:
        """(N, 4 + 9 * action_memory + 3 * len(trail) (+ 3)) float32: distance, sin and cos of
        the relative bearing, height difference, then the one-hot codes of the last actions,
        newest first, then the trail (forward, left, up to each past position, squashed), then
        the measured velocity (``goal_velocity``)."""
        sim = self.sim
        d = sim.scene.dest[sim.scene_of, :3] - (sim.position + self.sensors.gps_error)
        bearing = np.arctan2(d[:, 1], d[:, 0]) - sim.yaw
        dist = np.linalg.norm(d, axis=1)
        rise = d[:, 2]
        if self.config.goal_horizon is not None:  # a waypoint on the line, at most this far
            scale = np.minimum(1.0, self.config.goal_horizon / np.maximum(dist, 1e-9))
            dist, rise = dist * scale, rise * scale
        lim = self.config.max_goal_distance
        goal = np.stack([np.minimum(dist, lim), np.sin(bearing), np.cos(bearing),
                         np.clip(rise, -lim, lim)], axis=1).astype(np.float32)
        parts = [goal]
        if self.config.action_memory:
            codes = np.zeros((self.num, self.config.action_memory, NUM_ACTIONS), np.float32)
            slot, age = np.nonzero(self.last_actions >= 0)
            codes[slot, age, self.last_actions[slot, age]] = 1.0
            parts.append(codes.reshape(self.num, -1))
        if self.config.trail:
            parts.append(self._trail().reshape(self.num, -1))
        if self.config.goal_velocity:
            parts.append(self._body_velocity())
        return np.concatenate(parts, axis=1) if len(parts) > 1 else goal

    def _body_velocity(self) -> np.ndarray:
        """(N, 3) float32: each UAV's velocity forward, left and up of its heading, in units of
        its commanded speed, clipped (the kinematic UAV, which has no velocity, reads 0)."""
        sim = self.sim
        v = self.sensors.velocity(sim.velocity, self.rngs)
        c, s = np.cos(sim.yaw), np.sin(sim.yaw)
        local = np.stack([c * v[:, 0] + s * v[:, 1], c * v[:, 1] - s * v[:, 0], v[:, 2]], 1)
        return np.clip(local / self.config.flight.speed, -VELOCITY_CLIP,
                       VELOCITY_CLIP).astype(np.float32)

    def _trail(self) -> np.ndarray:
        """(N, len(trail), 3) float32: each past position of the trail from the UAV's own frame
        (forward, left, up), squashed by ``trail_scale``."""
        sim, cfg = self.sim, self.config
        here = sim.position + self.sensors.odometry_error
        d = self.past[:, list(cfg.trail)] - here[:, None, :]
        c, s = np.cos(sim.yaw)[:, None], np.sin(sim.yaw)[:, None]
        local = np.stack([c * d[..., 0] + s * d[..., 1], c * d[..., 1] - s * d[..., 0],
                          d[..., 2]], axis=-1)
        return (local / (cfg.trail_scale + np.abs(local))).astype(np.float32)

    def state_arrays(self, indices: np.ndarray | slice = slice(None)) -> dict[str, np.ndarray]:
        """The info keys that describe the state of slots ``indices`` (all by default), one
        array per key: the vector env's infos, and the single env's for one slot."""
        sim = self.sim
        d = sim.position[indices] - sim.scene.dest[sim.scene_of[indices], :3]
        return {"position": sim.position[indices].copy(),
                "yaw": sim.yaw[indices].astype(np.float64),
                "distance_to_goal": np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]
                                            + d[:, 2] * d[:, 2]),
                "steps": sim.steps[indices].astype(np.int64),
                "path_length": self.path_length[indices].astype(np.float64)}

    def state_info(self, i: int) -> dict:
        """The info keys that describe slot i's state (reset and step infos)."""
        state = self.state_arrays(np.array([i]))
        return {"position": state["position"][0], "yaw": float(state["yaw"][0]),
                "distance_to_goal": float(state["distance_to_goal"][0]),
                "steps": int(state["steps"][0]), "path_length": float(state["path_length"][0])}

    def step_info(self, i: int, result: StepResult) -> dict:
        """Slot i's full step info (the keys of docs/design.md, "Step info")."""
        info = self.state_info(i)
        info["event"] = EVENT_NAMES[result.events[i]]
        info["collided_with"] = HIT_NAMES[result.hit[i]]
        return info

    def render_frame(self, i: int, observation: np.ndarray) -> np.ndarray:
        """A picture for people: slot i's own view (scaled up) beside a chase view."""
        sim = self.sim
        chase = self.viewer.chase(sim.scene, sim.position[i:i + 1], sim.yaw[i:i + 1],
                                  sim.scene_of[i:i + 1], "rgb", self.chase)[0]
        return side_by_side(observation, chase)
