"""Cameras: the UAV's first-person view and a chase view from behind and above.

:class:`Renderer` turns UAV poses into pixels through one call of the batched ray caster
(:func:`uavdqn.render.raycast.render_batch`) for all N cameras.

Example:
    >>> import numpy as np
    >>> from uavdqn import City
    >>> from uavdqn.render import CameraConfig, Renderer
    >>> from uavdqn.world import SceneBatch
    >>> city = City.preset("tiny")
    >>> frames = Renderer(CameraConfig()).first_person(
    ...     SceneBatch.from_city(city), np.array([city.start.position]), np.zeros(1))
    >>> frames.shape, frames.dtype
    ((1, 84, 84, 1), dtype('uint8'))
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavdqn.render.raycast import (
    MODE_DEPTH,
    MODE_GRAY,
    MODE_RGB,
    bounds_level,
    render_batch,
    render_level,
)
from uavdqn.validation import checked, int_in, number_in, one_of, positive_number, validate
from uavdqn.world.scene import SceneBatch
from uavdqn.world.sweep import sweep

MODES = {"gray": MODE_GRAY, "rgb": MODE_RGB, "depth": MODE_DEPTH}
#: How pixel columns map to directions: ``pinhole`` (a flat image plane, straight lines stay
#: straight, fov below 180 degrees) or ``cylindrical`` (columns evenly spaced in angle, like a
#: panorama; any fov up to 360 degrees, and no stretching towards the edges).
PROJECTIONS = ("pinhole", "cylindrical")


@dataclass(frozen=True)
class CameraConfig:
    """A camera's image and lens.

    Attributes:
        width, height: image size in pixels.
        fov_deg: horizontal field of view in degrees (10..170 for ``pinhole``, 10..360 for
            ``cylindrical``).
        projection: one of :data:`PROJECTIONS`. A pinhole image spends most of its columns on
            its edges when the fov is wide (at 120 degrees a centre pixel spans 4.7 degrees
            and an edge pixel 1.2 on a 42-pixel image); a cylindrical one spends them evenly.
        pitch_deg: camera tilt in degrees (negative looks down).
        far: far plane in metres; depth images saturate there.
        beacon_min_pixels: the destination beacon is drawn at least this many pixels wide.
    """

    width: int = checked(84, int_in(8, 4096, "pixels"))
    height: int = checked(84, int_in(8, 4096, "pixels"))
    fov_deg: float = 90.0
    projection: str = checked("pinhole", one_of(PROJECTIONS))
    pitch_deg: float = checked(0.0, number_in(-89.0, 89.0, "degrees"))
    far: float = checked(300.0, positive_number)
    beacon_min_pixels: float = 2.0

    def __post_init__(self) -> None:
        validate(self)
        top = 170.0 if self.projection == "pinhole" else 360.0
        if number_in(10.0, top)(self.fov_deg) is not None:
            hint = " (wider needs projection='cylindrical')" if self.projection == "pinhole" \
                else ""
            raise ValueError(f"fov_deg must be within 10..{top:g} degrees for a "
                             f"{self.projection} camera, got {self.fov_deg!r}{hint}")


@dataclass(frozen=True)
class ChaseConfig:
    """Where the chase camera sits relative to the UAV: ``distance`` behind, ``height`` above,
    looking down by ``pitch_deg``; the UAV is drawn as a sphere of ``uav_radius``."""

    distance: float = 7.0
    height: float = 3.0
    pitch_deg: float = -18.0
    uav_radius: float = 0.6


def lens_columns(camera: CameraConfig) -> tuple[np.ndarray, float, float]:
    """The lens as the ray caster takes it: ``(col_dir, tan_v, beacon_angle)``.

    ``col_dir`` (W, 2) holds, for each pixel column, the forward and rightward components of
    its horizontal direction (pinhole: 1 and the tangent of the column's angle; cylindrical:
    cosine and sine of an angle evenly spaced across the fov). ``tan_v`` sets the vertical
    extent so that pixels are square at the image centre; ``beacon_angle`` is the angular
    radius of ``beacon_min_pixels`` pixels there.
    """
    w, h = camera.width, camera.height
    frac = 2.0 * (np.arange(w) + 0.5) / w - 1.0
    half = math.radians(camera.fov_deg) / 2
    if camera.projection == "pinhole":
        centre = math.tan(half)
        col_dir = np.stack([np.ones(w), frac * centre], axis=1)
    else:
        centre = half
        col_dir = np.stack([np.cos(frac * half), np.sin(frac * half)], axis=1)
    return (np.ascontiguousarray(col_dir), centre * h / w,
            camera.beacon_min_pixels * centre / w)


class Renderer:
    """Renders batches of cameras with a fixed :class:`CameraConfig`."""

    def __init__(self, camera: CameraConfig | None = None) -> None:
        self.camera = camera or CameraConfig()
        self._lens = lens_columns(self.camera)
        # a level camera's column directions and row slopes (bounds_depth's rays)
        col_dir, tan_v, _ = self._lens
        c, h = np.ascontiguousarray(col_dir[:, 0]), np.ascontiguousarray(col_dir[:, 1])
        length = np.sqrt(c * c + h * h)
        rows = self.camera.height
        slope = (1.0 - 2.0 * (np.arange(rows) + 0.5) / rows)[:, None] * tan_v / length
        self._level_rays = (c, h, length, slope, np.sqrt(1.0 + slope * slope))

    def render(self, scene: SceneBatch, positions: np.ndarray, yaws: np.ndarray,
               pitches: np.ndarray | None = None, scene_of: np.ndarray | None = None,
               mode: str = "gray", markers: np.ndarray | None = None,
               out: np.ndarray | None = None) -> np.ndarray:
        """Render N cameras.

        Args:
            positions: (N, 3) camera positions; yaws: (N,) headings in radians.
            pitches: (N,) radians (default the config's pitch).
            scene_of: (N,) scene index of each camera (default 0).
            mode: ``gray`` -> (N, H, W, 1) uint8, ``rgb`` -> (N, H, W, 3) uint8,
                ``depth`` -> (N, H, W, 1) float32 metres.
            markers: (N, 4) spheres to draw (the UAV in a chase view).
            out: optional preallocated output of the right shape and dtype.
        """
        if mode not in MODES:
            raise ValueError(f"mode must be one of {sorted(MODES)}, got {mode!r}")
        positions = np.ascontiguousarray(np.atleast_2d(positions), dtype=np.float64)
        n = len(positions)
        cam = self.camera
        yaws = np.ascontiguousarray(np.broadcast_to(yaws, (n,)), dtype=np.float64)
        if pitches is None:
            pitches = np.full(n, math.radians(cam.pitch_deg))
        pitches = np.ascontiguousarray(np.broadcast_to(pitches, (n,)), dtype=np.float64)
        scene_of = (np.zeros(n, np.int64) if scene_of is None
                    else np.ascontiguousarray(scene_of, dtype=np.int64))
        markers = (np.zeros((n, 4)) if markers is None
                   else np.ascontiguousarray(markers, dtype=np.float64))
        channels = 3 if mode == "rgb" else 1
        dtype = np.float32 if mode == "depth" else np.uint8
        shape = (n, cam.height, cam.width, channels)
        if out is None:
            out = np.empty(shape, dtype=dtype)
        elif out.shape != shape or out.dtype != dtype:
            raise ValueError(f"out must be {dtype.__name__} {shape}, got {out.dtype} {out.shape}")
        u8 = out if mode != "depth" else np.empty((n, 1, 1, 1), np.uint8)
        depth = out[..., 0] if mode == "depth" else np.empty((n, 1, 1), np.float32)
        col_dir, tan_v, beacon_angle = self._lens
        common = (col_dir, tan_v, MODES[mode], float(cam.far), beacon_angle,
                  scene.ptype, scene.params, scene.kind, scene.tint, scene.bounds, scene.dest,
                  scene.max_height, scene.grid_cell, scene.grid_n, scene.cell_offset,
                  scene.cell_start, scene.cell_items, scene.cell_max_height, u8, depth)
        if np.all(pitches == 0.0):
            render_level(positions, yaws, scene_of, markers, *common)
        else:
            render_batch(positions, yaws, pitches, scene_of, markers, *common)
        return out

    def bounds_depth(self, scene: SceneBatch, positions: np.ndarray, yaws: np.ndarray,
                     scene_of: np.ndarray | None = None) -> np.ndarray:
        """(N, H, W) distance (m) along each pixel's ray of a level camera to the map's edge
        walls and its ceiling, capped at the far plane: what a depth image shows when the
        edges of the map are drawn as walls (the env option ``visible_bounds``). The rays are
        the level kernel's, column by column (:func:`uavdqn.render.raycast.render_level`)."""
        positions = np.atleast_2d(np.asarray(positions, dtype=np.float64))
        n = len(positions)
        yaws = np.broadcast_to(np.asarray(yaws, dtype=np.float64), (n,))
        scene_of = np.zeros(n, np.int64) if scene_of is None else np.asarray(scene_of)
        size = scene.bounds[scene_of]  # (N, 3): x, y extents, ceiling (a fresh array)
        return bounds_level(size, np.ascontiguousarray(positions), np.cos(yaws), np.sin(yaws),
                            *self._level_rays, float(self.camera.far))

    def first_person(self, scene: SceneBatch, positions: np.ndarray, yaws: np.ndarray,
                     scene_of: np.ndarray | None = None, mode: str = "gray",
                     out: np.ndarray | None = None) -> np.ndarray:
        """What each UAV sees: a camera at its centre looking along its heading."""
        return self.render(scene, positions, yaws, None, scene_of, mode, None, out)

    def chase(self, scene: SceneBatch, positions: np.ndarray, yaws: np.ndarray,
              scene_of: np.ndarray | None = None, mode: str = "rgb",
              chase: ChaseConfig | None = None) -> np.ndarray:
        """A third-person view from behind and above each UAV, with the UAV drawn."""
        cams, markers = chase_poses(scene, positions, yaws, scene_of, chase or ChaseConfig())
        pitch = np.full(len(cams), math.radians((chase or ChaseConfig()).pitch_deg))
        return self.render(scene, cams, yaws, pitch, scene_of, mode, markers)


def chase_poses(scene: SceneBatch, positions: np.ndarray, yaws: np.ndarray,
                scene_of: np.ndarray | None, chase: ChaseConfig) -> tuple[np.ndarray, np.ndarray]:
    """Chase camera positions (N, 3), pulled towards the UAV where a wall is in the way (like
    a game camera), and the UAV marker spheres (N, 4)."""
    positions = np.atleast_2d(np.asarray(positions, dtype=np.float64))
    yaws = np.broadcast_to(np.asarray(yaws, dtype=np.float64), (len(positions),))
    back = np.stack([-np.cos(yaws) * chase.distance, -np.sin(yaws) * chase.distance,
                     np.full(len(yaws), chase.height)], axis=1)
    wanted = positions + back
    frac, _, _ = sweep(scene, positions, wanted, 0.3, scene_of)
    cams = positions + back * frac[:, None]
    markers = np.concatenate([positions, np.full((len(positions), 1), chase.uav_radius)], axis=1)
    return cams, markers
