"""Seeded procedural cities: a street grid, blocks of buildings and parks, trees, and a route.

:func:`generate_city` lays streets along x and y, fills each block either with a park of
trees or with lots carrying buildings of widely varied heights (low houses, mid-rise blocks,
towers), plants trees along the streets, and then draws a start and a destination in free space
with clearance, far apart, such that the straight line between them is blocked by an obstacle
and the planner finds a path. The same spec and seed give the same city.

Example:
    >>> from uavdqn.world import generate_city
    >>> city = generate_city("easy", seed=1)
    >>> city.name, len(city.buildings) > 0
    ('easy-1', True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from uavdqn.errors import GenerationError
from uavdqn.world.city import City, Destination, Pose
from uavdqn.world.geometry import obstacle_clearance
from uavdqn.world.layout import block_layout, draw_tree
from uavdqn.world.planner import route_reachable
from uavdqn.world.scene import SceneBatch
from uavdqn.world.sweep import sweep


@dataclass(frozen=True)
class CitySpec:
    """Parameters of the procedural generator; each difficulty preset is one of these.

    Attributes:
        size: (x extent, y extent, ceiling) in metres.
        block: (min, max) side length of a city block in metres.
        street_width: width of the streets between blocks in metres.
        max_lots: a block is split into up to this many lots along each axis.
        height_mix: probabilities of (low house, mid-rise, tower) per building.
        low_height, mid_height, tower_height: (min, max) heights of each class in metres.
        empty_lot: probability that a lot stays empty (a plaza).
        park_fraction: probability that a block is a park full of trees.
        park_tree_spacing: minimum distance between park trees in metres.
        street_tree_spacing: distance between street trees in metres (0: none).
        street_tree_prob: probability that a street-tree slot holds a tree.
        crown_radius: (min, max) tree crown radius; trunk_height: (min, max).
        cone_fraction: probability that a tree is a conifer (cone crown).
        altitude: (min, max) height of the start and the destination in metres.
        clearance: minimum free distance around the start and destination centres.
        min_separation: minimum start-destination distance as a fraction of the map diagonal.
        max_separation: maximum start-destination distance, likewise (1: no limit).
        destination_radius: radius of the destination sphere in metres.
        require_blocked_line: demand that the straight start-destination line hits an obstacle.
        uav_radius: UAV radius used for the blocked-line and reachability checks.
        planner_resolution: voxel size of the reachability check in metres.
        max_tries: route draws per layout before a new layout is drawn.
        walls: a layout of this many long high walls across the map, each with one or two
            gaps, instead of blocks and streets (0: blocks and streets).
        wall_gap: (min, max) width of a gap in a wall in metres.
    """

    size: tuple[float, float, float] = (160.0, 160.0, 60.0)
    block: tuple[float, float] = (20.0, 34.0)
    street_width: float = 12.0
    max_lots: int = 2
    height_mix: tuple[float, float, float] = (0.35, 0.45, 0.20)
    low_height: tuple[float, float] = (4.0, 10.0)
    mid_height: tuple[float, float] = (12.0, 28.0)
    tower_height: tuple[float, float] = (32.0, 55.0)
    empty_lot: float = 0.08
    park_fraction: float = 0.15
    park_tree_spacing: float = 5.0
    street_tree_spacing: float = 12.0
    street_tree_prob: float = 0.5
    crown_radius: tuple[float, float] = (1.2, 2.8)
    trunk_height: tuple[float, float] = (1.5, 4.0)
    cone_fraction: float = 0.35
    altitude: tuple[float, float] = (3.0, 10.0)
    clearance: float = 3.0
    min_separation: float = 0.5
    max_separation: float = 1.0
    destination_radius: float = 3.0
    require_blocked_line: bool = True
    uav_radius: float = 0.5
    planner_resolution: float = 2.0
    max_tries: int = 60
    walls: int = 0
    wall_gap: tuple[float, float] = (5.0, 9.0)

    def __post_init__(self) -> None:
        if any(not (s > 0 and math.isfinite(s)) for s in self.size):
            raise ValueError(f"size must be three positive numbers, got {self.size!r}")
        if not (0 < self.block[0] <= self.block[1]):
            raise ValueError(f"block must be (min, max) with 0 < min <= max, got {self.block!r}")
        if abs(sum(self.height_mix) - 1.0) > 1e-6:
            raise ValueError(f"height_mix must sum to 1, got {self.height_mix!r}")
        if not (0 < self.min_separation < 1):
            raise ValueError("min_separation is a fraction of the map diagonal in (0, 1), "
                             f"got {self.min_separation!r}")


#: Random-city difficulty presets (density and height spread grow with difficulty).
DIFFICULTIES: dict[str, CitySpec] = {
    "easy": CitySpec(size=(120.0, 120.0, 50.0), block=(24.0, 36.0), street_width=14.0,
                     height_mix=(0.55, 0.40, 0.05), tower_height=(30.0, 40.0),
                     park_fraction=0.25, street_tree_prob=0.3, min_separation=0.45),
    "medium": CitySpec(),
    "hard": CitySpec(size=(200.0, 200.0, 80.0), block=(16.0, 30.0), street_width=10.0,
                     max_lots=3, height_mix=(0.25, 0.45, 0.30), tower_height=(35.0, 75.0),
                     empty_lot=0.04, park_fraction=0.1, park_tree_spacing=4.0,
                     street_tree_spacing=9.0, street_tree_prob=0.7, altitude=(3.0, 14.0),
                     min_separation=0.55),
}

#: City styles the random difficulties do not make, for judging robustness to layout style
#: (``difficulty=`` takes them too): a dense downtown grid of tall towers with narrow streets;
#: low houses among hundreds of trees, flown at 2.5-6 m; long high walls with one or two gaps.
STYLES: dict[str, CitySpec] = {
    "downtown": CitySpec(size=(180.0, 180.0, 80.0), block=(14.0, 24.0), street_width=7.0,
                         max_lots=3, height_mix=(0.05, 0.35, 0.60), mid_height=(15.0, 30.0),
                         tower_height=(40.0, 76.0), empty_lot=0.02, park_fraction=0.02,
                         street_tree_spacing=10.0, street_tree_prob=0.2,
                         altitude=(3.0, 12.0), clearance=2.5),
    "forest": CitySpec(size=(140.0, 140.0, 30.0), block=(18.0, 30.0), street_width=9.0,
                       height_mix=(1.0, 0.0, 0.0), low_height=(3.0, 7.0), empty_lot=0.3,
                       park_fraction=0.6, park_tree_spacing=3.2, street_tree_spacing=5.0,
                       street_tree_prob=0.9, crown_radius=(1.0, 2.4),
                       trunk_height=(1.5, 3.5), altitude=(2.5, 6.0), clearance=2.0,
                       min_separation=0.45),
    "walls": CitySpec(size=(150.0, 150.0, 40.0), walls=3, altitude=(3.0, 12.0),
                      min_separation=0.5),
}
DIFFICULTIES.update(STYLES)

#: A difficulty that draws a new layout style every city (:func:`random_spec`).
MIXED = "mixed"
#: The bases ``mixed`` draws from, equally often.
MIX_BASES = ("medium", "hard", *STYLES)


def random_spec(rng: np.random.Generator) -> CitySpec:
    """A spec of randomised statistics, for training that must not learn one generator: the
    base is one of :data:`MIX_BASES` (equally likely), and its block size, street width,
    heights, park share and tree density are scaled at random."""
    name = str(rng.choice(list(MIX_BASES)))
    base = DIFFICULTIES[name]
    if base.walls:
        return replace(base, walls=int(rng.integers(1, 5)))
    k = rng.uniform(0.75, 1.3)
    street = float(np.clip(base.street_width * rng.uniform(0.7, 1.3), 6.0, 16.0))
    return replace(base, block=(base.block[0] * k, base.block[1] * k), street_width=street,
                   park_fraction=float(np.clip(base.park_fraction * rng.uniform(0.5, 2.0),
                                               0.0, 0.7)),
                   street_tree_prob=float(np.clip(base.street_tree_prob
                                                  * rng.uniform(0.5, 1.5), 0.0, 1.0)),
                   tower_height=(base.tower_height[0],
                                 min(base.tower_height[1] * rng.uniform(0.8, 1.1),
                                     base.size[2] - 2.0)))

#: The spec the shipped ``paper`` city was generated from (``scripts/make_presets.py``): a dense
#: 200 m x 200 m downtown with houses to towers and many trees, start and destination at
#: opposite corners.
PAPER_SPEC = CitySpec(size=(200.0, 200.0, 80.0), block=(18.0, 30.0), street_width=11.0,
                      max_lots=2, height_mix=(0.3, 0.45, 0.25), tower_height=(35.0, 70.0),
                      empty_lot=0.05, park_fraction=0.12, street_tree_spacing=10.0,
                      street_tree_prob=0.6, altitude=(4.0, 10.0), min_separation=0.75)


@dataclass
class _Layout:
    """A layout as arrays, as :meth:`City._from_rows` takes them: a row per building (centre
    x, centre y, size x, size y, height) and per tree
    (:func:`~uavdqn.world.geometry.tree_columns`)."""

    boxes: np.ndarray
    trees: np.ndarray


def rounded_as_python(values: np.ndarray, ndigits: int) -> list[float]:
    """``[round(v, ndigits) for v in values]``, the same doubles, mostly in NumPy.

    Python rounds a double's exact decimal value, half to even, and returns the double nearest
    the result. ``rint(v * 10**ndigits)`` is the same integer unless the scaled value lies
    within a rounding error of a half (the product is inexact just there): those few values are
    rounded by Python itself. The integer over ``10**ndigits``, a correctly rounded division, is
    then the double nearest that decimal, Python's answer (``tests/test_generator.py``).
    """
    return _rounded(values, ndigits).tolist()


def _rounded(values: np.ndarray, ndigits: int) -> np.ndarray:
    """:func:`rounded_as_python` as an array."""
    values = np.asarray(values, dtype=np.float64)
    scale = 10.0 ** ndigits
    scaled = values * scale
    with np.errstate(invalid="ignore"):
        near_half = ~(np.abs(scaled - np.floor(scaled) - 0.5) > 1e-6) | ~(np.abs(scaled) < 2e9)
    out = np.rint(scaled) / scale
    for k in np.flatnonzero(near_half).tolist():
        out[k] = round(float(values[k]), ndigits)
    return out


def _tree_rows(rows: np.ndarray) -> np.ndarray:
    """The trees of drawn rows (:mod:`uavdqn.world.layout`'s tree columns) as
    :func:`~uavdqn.world.geometry.tree_columns` rows, rounded to the centimetre: the position,
    the trunk and the crown's heights (not its radius). A sphere's base and top and a cone's
    centre stay 0, as :class:`~uavdqn.world.city.Crown` leaves them."""
    rows = np.asarray(rows, dtype=np.float64).reshape(-1, 6)
    x, y, radius, trunk_h, trunk_r, cone = rows.T
    sphere = np.isnan(cone)
    # every value rounded in one call: x, y, the trunk, a sphere's centre, a cone's base and apex
    x, y, trunk_r, trunk_h, centre, base, apex = _rounded(np.concatenate([
        x, y, trunk_r, trunk_h, trunk_h + radius * 0.8, trunk_h * 0.8,
        trunk_h + np.where(sphere, 0.0, cone) * radius]), 2).reshape(7, len(rows))
    out = np.zeros((len(rows), 9))
    out[:, 0], out[:, 1], out[:, 2], out[:, 3], out[:, 4] = x, y, trunk_r, trunk_h, radius
    out[:, 5] = np.where(sphere, centre, 0.0)
    out[:, 6] = np.where(sphere, 0.0, base)
    out[:, 7] = np.where(sphere, 0.0, apex)
    out[:, 8] = ~sphere
    return out


def _layout(rng: np.random.Generator, spec: CitySpec) -> _Layout:
    """The city's buildings and trees: walls, or blocks and streets
    (:func:`~uavdqn.world.layout.block_layout`)."""
    if spec.walls:
        return _wall_layout(rng, spec)
    mix = np.asarray(spec.height_mix, dtype=np.float64)
    cdf = mix.cumsum()
    cdf /= cdf[-1]  # as Generator.choice normalises p
    heights = np.array([spec.low_height, spec.mid_height, spec.tower_height], np.float64)
    buildings, trees = block_layout(
        rng, np.asarray(spec.size, np.float64), np.asarray(spec.block, np.float64),
        float(spec.street_width), int(spec.max_lots), float(spec.park_fraction),
        float(spec.empty_lot), cdf, heights, float(spec.park_tree_spacing),
        np.asarray(spec.crown_radius, np.float64), np.asarray(spec.trunk_height, np.float64),
        float(spec.cone_fraction), float(spec.street_tree_spacing),
        float(spec.street_tree_prob))
    boxes = np.array(buildings[:, :5], dtype=np.float64)
    boxes[:, 4] = _rounded(buildings[:, 4], 1)
    return _Layout(boxes=boxes, trees=_tree_rows(trees))


def _wall_layout(rng: np.random.Generator, spec: CitySpec) -> _Layout:
    """Long high walls across the map (all along x or all along y), each broken by one or two
    gaps, with a few trees between them."""
    boxes = []
    sx, sy, sz = spec.size
    along_x = rng.random() < 0.5
    span, across = (sy, sx) if along_x else (sx, sy)
    positions = np.sort(rng.uniform(0.25, 0.75, spec.walls)) * across
    for pos in positions:
        thick = rng.uniform(1.0, 2.5)
        height = round(sz - rng.uniform(0.5, 2.0), 1)
        gaps = sorted(rng.uniform(0.15, 0.85, int(rng.integers(1, 3))) * span)
        edges = [0.05]  # rounded to centimetres, the wall stays inside the map
        for g in gaps:
            half = rng.uniform(*spec.wall_gap) / 2
            edges += [max(0.05, g - half), min(span - 0.05, g + half)]
        edges.append(span - 0.05)
        for a, b in zip(edges[::2], edges[1::2]):
            if b - a < 1.0:
                continue
            centre, size = ((pos, (a + b) / 2), (thick, b - a)) if along_x else \
                (((a + b) / 2, pos), (b - a, thick))
            boxes.append((round(centre[0], 2), round(centre[1], 2), round(size[0], 2),
                          round(size[1], 2), height))
    r_max = spec.crown_radius[1]
    rows = []
    for _ in range(int(rng.integers(5, 25))):
        x, y = rng.uniform(r_max + 1, sx - r_max - 1), rng.uniform(r_max + 1, sy - r_max - 1)
        w = x if along_x else y
        if np.min(np.abs(positions - w)) > r_max + 2.0:
            rows.append(draw_tree(rng, float(x), float(y),
                                  np.asarray(spec.crown_radius, np.float64),
                                  np.asarray(spec.trunk_height, np.float64),
                                  float(spec.cone_fraction), float(r_max)))
    return _Layout(boxes=np.array(boxes, dtype=np.float64).reshape(-1, 5),
                   trees=_tree_rows(np.array(rows, dtype=np.float64)))


def _draw_point(rng: np.random.Generator, spec: CitySpec, city: City) -> tuple | None:
    sx, sy, _ = spec.size
    m = spec.clearance + 0.5
    for _ in range(200):
        p = (round(rng.uniform(m, sx - m), 2), round(rng.uniform(m, sy - m), 2),
             round(rng.uniform(*spec.altitude), 2))
        clearance, _, _ = obstacle_clearance(city, p)
        if clearance >= spec.clearance:
            return p
    return None


def place_route(city: City, spec: CitySpec, rng: np.random.Generator, *,
                many: bool = False) -> City | None:
    """Draw a start and a destination for ``city`` meeting the spec's route rules.

    ``many`` says that this layout will draw many routes (a fixed city's random routes): its
    free space is then labelled once and every route's check is a lookup. So is a layout of
    walls, whose first draw is often cut off by them (a failed search exhausts the
    destination's side). Otherwise the first draw is checked by A* and only a second draw
    labels the layout. Either way the answers, and so the routes drawn, are the planner's.

    Returns the city with the route, or None when ``spec.max_tries`` draws all failed.
    """
    diag = math.hypot(spec.size[0], spec.size[1])
    scene = SceneBatch.from_city(city)
    many = many or spec.walls > 0
    checked = 0
    for _ in range(spec.max_tries):
        a = _draw_point(rng, spec, city)
        b = _draw_point(rng, spec, city)
        if a is None or b is None or not (spec.min_separation * diag <= math.dist(a, b)
                                           <= spec.max_separation * diag):
            continue
        if spec.require_blocked_line:
            frac, _, _ = sweep(scene, np.array(a), np.array(b), spec.uav_radius)
            if frac[0] >= 1.0:
                continue
        yaw = round(math.degrees(math.atan2(b[1] - a[1], b[0] - a[0])), 2)
        routed = city.with_route(Pose(position=a, yaw_deg=yaw),
                                 Destination(position=b, radius=spec.destination_radius))
        checked += 1
        if route_reachable(routed, spec.uav_radius, spec.planner_resolution,
                           label=many or checked > 1):
            return routed
    return None


def generate_city(spec: CitySpec | str = "medium", seed: int | np.random.Generator | None = None,
                  name: str | None = None, **overrides: Any) -> City:
    """Generate a city with a start and destination, reproducibly from ``seed``.

    Args:
        spec: a :class:`CitySpec`, a difficulty or style name (:data:`DIFFICULTIES`), or
            ``mixed`` (a randomised spec per city, :func:`random_spec`).
        seed: an int seed or a NumPy ``Generator``.
        name: the city's name (default ``"<difficulty>-<seed>"``).
        **overrides: fields of the spec to replace, for example ``size=(100, 100, 40)``.

    Raises:
        ValueError: an unknown difficulty or a bad spec field.
        RuntimeError: no valid route could be placed after many layouts (a spec too dense).
    """
    label = spec if isinstance(spec, str) else "city"
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    if spec == MIXED:
        spec = random_spec(rng)
    if isinstance(spec, str):
        if spec not in DIFFICULTIES:
            raise ValueError(f"unknown difficulty {spec!r}; choose one of "
                             f"{sorted([*DIFFICULTIES, MIXED])}")
        spec = DIFFICULTIES[spec]
    if overrides:
        spec = replace(spec, **overrides)
    if name is None:
        name = f"{label}-{seed}" if isinstance(seed, int) else label
    for _ in range(20):
        layout = _layout(rng, spec)
        sx, sy, sz = spec.size
        placeholder = City._from_rows(name, (sx, sy, sz), layout.boxes, layout.trees,
                                      Pose(position=(0.0, 0.0, 0.0)),
                                      Destination(position=(0.0, 0.0, 0.0)))
        city = place_route(placeholder, spec, rng)
        if city is not None:
            return city
    raise GenerationError(
        f"could not place a reachable, blocked route in 20 layouts of {name!r}; "
        "lower the density (park_fraction, street_tree_prob) or min_separation")
