"""Every option of the uavdqn environments, reachable as ``gymnasium.make(id, **kwargs)``.

An :class:`EnvConfig` holds the task's own options and is composed of the parts it passes on:
the UAV's :class:`~uavdqn.sim.config.FlightConfig`, the :class:`~uavdqn.sim.config.RewardConfig`
and the agent camera's :class:`~uavdqn.render.camera.CameraConfig`. Users set every option by
one flat keyword (``speed=4``, ``reward_collision=-50``, ``width=42``);
:data:`PART_OPTIONS` routes each such keyword to its part's field, so no field is declared
twice.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, replace
from typing import Any

from uavdqn.envs.sensors import FIELD, REALISMS
from uavdqn.render.camera import MODES, CameraConfig
from uavdqn.sim.actions import NUM_ACTIONS
from uavdqn.sim.config import FlightConfig, RewardConfig
from uavdqn.validation import (
    boolean,
    checked,
    drop_retired,
    fraction,
    int_in,
    nonnegative_finite,
    number_in,
    one_of,
    positive_finite,
    positive_int,
    validate,
)
from uavdqn.world.city import City
from uavdqn.world.generator import DIFFICULTIES, MIXED

CAMERAS = ("first_person", "chase")
ROUTES = ("fixed", "random")
#: Observations that are the depth image as uint8 bytes (linear and inverse).
DEPTH_BYTES = ("nearness", "inverse_depth")
#: The observation images: the renderer's modes plus the depth bytes.
OBSERVATIONS = (*MODES, *DEPTH_BYTES)
#: How closer/farther is measured: the straight distance to the destination (the paper) or
#: the planner's remaining path length.
PROGRESS = ("euclidean", "path")


#: What each sensor error needs in order to act on the observation.
_SENSOR_NEEDS = {"depth_noise": "a depth observation (depth, nearness or inverse_depth)",
                 "pixel_dropout": "a depth observation (depth, nearness or inverse_depth)",
                 "gps_noise_std": "the goal vector (goal_vector=True)",
                 "odometry_drift": "a trail", "velocity_noise_std": "goal_velocity=True"}

#: The measured velocity in the goal vector (``goal_velocity``) is clipped to this many
#: times ``speed``.
VELOCITY_CLIP = 3.0

#: Options of earlier versions that are gone, the value that meant "off" and the version that
#: removed them: that value is accepted (saved configs load) and any other refused.
RETIRED_OPTIONS: dict[str, tuple[object, str]] = {"mix_weights": (None, "0.3")}


#: The flat keywords that set a part's field: keyword -> (part, field of that part).
PART_OPTIONS: dict[str, tuple[str, str]] = {
    **{name: ("lens", name) for name in ("width", "height", "fov_deg", "projection",
                                          "pitch_deg")},
    **{name: ("flight", name) for name in ("speed", "climb_speed", "control_period",
                                            "yaw_step_deg", "dynamics", "time_constant",
                                            "max_accel", "wind_gust_std", "wind_gust_tau",
                                            "wind_speed", "wind_direction_deg",
                                            "position_noise_std", "airframe", "physics_hz",
                                            "randomize_airframe", "randomize_wind",
                                            "collision_prevention")},
    "uav_radius": ("flight", "radius"),
    **{f"reward_{name}": ("reward", name) for name in ("closer", "farther", "collision",
                                                        "destination", "idle")},
    "idle_tolerance": ("reward", "idle_tolerance"),
    "reward_shaping": ("reward", "shaping"),
}
_PART_TYPES = {"lens": CameraConfig, "flight": FlightConfig, "reward": RewardConfig}

#: The options that make the UAV an agent learned to fly: what it sees (camera, goal vector)
#: and how its actions move it. An agent flown on another env id keeps these and takes the
#: rest (city, route, rewards, limits) from that env.
SENSOR_OPTIONS = ("width", "height", "fov_deg", "projection", "pitch_deg", "observation",
                  "nearness_range", "inverse_depth_scale", "visible_bounds", "goal_vector",
                  "action_memory", "trail", "trail_scale", "goal_velocity", "goal_horizon",
                  "camera", "speed", "climb_speed", "control_period", "yaw_step_deg",
                  "uav_radius")

#: The sensor options that fix the shape or the meaning of what a network reads: an agent
#: flown with other values would get inputs it never learned (or of the wrong size), so
#: :func:`uavdqn.dqn.pilot.check_overrides` refuses them.
NETWORK_INPUTS = ("width", "height", "observation", "projection", "fov_deg", "goal_vector",
                  "action_memory", "trail", "goal_velocity")


def _city_or_name(v: Any) -> str | None:
    return None if isinstance(v, (City, str)) else "a City, a preset name or a path"


def _step_limit(v: Any) -> str | None:
    return None if v is None or positive_int(v) is None else "a positive integer or None"


def _difficulty(v: Any) -> str | None:
    names = sorted([*DIFFICULTIES, MIXED])
    return None if v is None or v in names else f"one of {names} or None"


def _trail(v: Any) -> str | None:
    ok = isinstance(v, (list, tuple)) and len(v) <= 16 and len(set(v)) == len(v) and all(
        isinstance(k, int) and not isinstance(k, bool) and 1 <= k <= 256 for k in v)
    return None if ok else "a list of at most 16 distinct step counts in 1..256"


def _horizon(v: Any) -> str | None:
    return None if v is None or number_in(10.0, 2000.0, "m")(v) is None else \
        "None or a distance in 10..2000 m"


@dataclass(frozen=True)
class EnvConfig:
    """Options of :class:`~uavdqn.envs.UAVCityEnv` and :class:`~uavdqn.envs.UAVVectorEnv`.

    Build it from flat keywords with :meth:`from_kwargs` (what ``gymnasium.make`` passes);
    :meth:`options` lists every keyword with its default.

    Task:
        city: a :class:`City`, a preset name (``paper``, ``tiny``, ``helsinki``) or a city file
            path.
        difficulty: ``easy``/``medium``/``hard`` draws a new random city, start and destination
            every episode (``city`` is then ignored); ``downtown``, ``forest`` and ``walls``
            draw cities of those styles; ``mixed`` draws a new style with randomised block,
            street, height and tree statistics every episode; None keeps ``city``.
        route: ``fixed`` restarts every episode at the city's start (the paper: after a
            collision the UAV restarts at the start point); ``random`` draws a new start and
            destination in the same city each episode.
        max_steps: the env's own episode step limit; reaching it truncates. None (the default
            of a single env) leaves the limit to Gymnasium's ``TimeLimit`` (``gymnasium.make``
            adds it at the id's limit, or at ``max_episode_steps``); the native vector env
            gets its id's limit.
        start_jitter: radius (m) of a horizontal disc around the start point from which each
            episode's start is drawn (0, the default and the paper: always the exact start).
            A drawn start that the UAV could not reach in a straight line from the nominal
            start without touching an obstacle is redrawn (the nominal start after 20 tries).
        yaw_jitter_deg: each episode's start heading is drawn uniformly within this many
            degrees of the start pose's heading (0: exact).
        start_on_path: probability that an episode starts instead at a uniformly drawn point
            of the planner's shortest path, heading along it (then jittered as above). A
            training curriculum in the manner of learning from a demonstration: the agent
            meets the destination early and its values flow back along the route. 0 (the
            default and the paper) always starts at the start pose; evaluate with 0.
    Observation:
        observation: ``gray`` (H x W x 1 uint8, the paper's and DQN's input), ``rgb``
            (H x W x 3 uint8), ``depth`` (H x W x 1 float32 metres) or ``nearness`` (H x W x 1
            uint8: ``255 * (1 - depth / nearness_range)``, 0 beyond that range; depth in the
            bytes a replay memory and a convolutional network take, near obstacles brightest)
            or ``inverse_depth`` (H x W x 1 uint8: ``255 * min(1, inverse_depth_scale /
            depth)``; the same bytes spent where a collision is decided: with the default
            scale a step of 0.2 m is 3-25 levels between 2 and 6 m, where ``nearness`` gives
            it 1 level; far depths share few levels).
        nearness_range: the depth (m) at which a ``nearness`` pixel reaches 0.
        inverse_depth_scale: the depth (m) at and below which an ``inverse_depth`` pixel is
            255; a pixel at depth d is ``255 * scale / d``.
        visible_bounds: in ``depth``, ``nearness`` and ``inverse_depth`` images of the
            first-person camera, draw the map's edges and its ceiling as walls (leaving the
            map or touching the ceiling is a collision that the camera otherwise cannot see
            coming). Off by default, as in 0.1.
        goal_vector: add the goal vector (distance m, sin and cos of the bearing to the
            destination relative to the heading, height difference m); the observation is then
            a Dict with keys ``image`` and ``goal``.
        action_memory: append to the goal vector the one-hot codes of the UAV's own last
            ``action_memory`` actions (9 entries each, newest first; all zeros before an
            episode's first steps). The agent's copy of its own commands, as R2D2 feeds its
            previous action: along a flat wall the depth frames of a sidestep repeat, and only
            this says which way the UAV has been going. 0 (the default): the 4-entry vector.
        trail: step counts k (for instance ``[8, 16, 32, 64]``); for each, append to the goal
            vector where the UAV was k steps ago (its start, early in an episode), as seen from
            where it is now: forward, left and up of its current heading, each squashed into
            (-1, 1) as ``d / (trail_scale + |d|)`` (metres). Its own odometry, no map: along a
            wall it says how far the UAV has already searched each way. Empty (the default):
            none.
        trail_scale: the distance (m) at which a trail entry reaches 0.5.
        goal_velocity: append to the goal vector the UAV's own measured velocity (forward,
            left and up of its heading, in units of ``speed``, clipped to +-3): what its IMU and
            visual odometry tell a real flight controller. Off by default.
        goal_horizon: metres (None, the default: off). Where the destination lies farther,
            the goal vector's distance and height difference are those of a waypoint this far
            along the straight line to it (the bearing is unchanged): a pilot trained on short
            routes then reads a long route as routes it knows, a carrot that moves with it.
    Sensor realism (:mod:`uavdqn.envs.sensors`; all off by default):
        depth_noise: relative Gaussian noise on each depth pixel (depth observations only).
        pixel_dropout: fraction of depth pixels that return nothing (read as the far plane).
        gps_noise_std: standard deviation (m) of the slowly wandering error of the position
            the goal vector is computed from.
        odometry_drift: error of the trail's dead reckoning per metre flown (a fraction).
        velocity_noise_std: Gaussian noise (m/s) on the measured velocity of
            ``goal_velocity``.
        realism: ``ideal`` (the default: exact sensors) or ``field``, which sets each of the
            five above that applies to this observation, and that is not given, to a plausible
            small-UAV value (:data:`uavdqn.envs.sensors.FIELD`).
        camera: ``first_person`` (the UAV's own camera) or ``chase`` (behind and above).
        lens: the agent camera (keywords ``width``, ``height``, ``fov_deg``, ``projection``,
            ``pitch_deg``; see :class:`CameraConfig`; ``projection: cylindrical`` allows a fov
            up to 360 degrees).
    Flight:
        flight: the UAV (keywords ``speed``, ``climb_speed``, ``control_period``,
            ``yaw_step_deg``, ``uav_radius``, ``dynamics``, ``time_constant``, ``max_accel``,
            ``wind_gust_std``, ``wind_gust_tau``, ``position_noise_std``; for
            ``dynamics="quadrotor"`` also ``wind_speed``, ``wind_direction_deg``, ``airframe``
            (a mapping of :class:`~uavdqn.sim.airframe.Airframe` fields), ``physics_hz``,
            ``randomize_airframe``, ``randomize_wind`` and ``collision_prevention``; see
            :class:`FlightConfig`).
    Reward (the paper's Table 1):
        progress: what ``closer`` and ``farther`` measure: ``euclidean`` (the paper: the
            straight distance to the destination) or ``path`` (the planner's remaining path
            length, its Dijkstra cost-to-go from the UAV's position: moving along a street
            that leads round a building is progress, flying into a dead end is not). Where the
            field has no finite value (inside the inflated clearance of a wall) the step falls
            back to the straight distance.
        reward: the table (keywords ``reward_closer``, ``reward_farther``,
            ``reward_collision``, ``reward_destination``, ``reward_idle``, ``idle_tolerance``,
            ``reward_shaping``: ``table`` or ``difference``, progress rewarded per step or
            per metre gained; see :class:`RewardConfig`).
    Rendering for people:
        render_width, render_height: size of the chase view in ``render()``.
    Speed:
        city_workers: processes that build a random-city env's next cities, or a fixed
            city's next random routes, ahead of its resets (:mod:`uavdqn.envs.prefetch`); the
            episodes are the same as with 0 (the default: each reset builds its city). Worth
            one per idle core when resets are frequent; it does nothing for a fixed route, and
            is refused where the episodes draw from the slot's generator
            (:attr:`episode_draws`: no city built ahead would ever be taken).
    """

    city: City | str = checked("paper", _city_or_name)
    difficulty: str | None = checked(None, _difficulty)
    route: str = checked("fixed", one_of(ROUTES))
    max_steps: int | None = checked(None, _step_limit)
    start_jitter: float = checked(0.0, nonnegative_finite)
    yaw_jitter_deg: float = checked(0.0, nonnegative_finite)
    start_on_path: float = checked(0.0, fraction)
    observation: str = checked("gray", one_of(OBSERVATIONS))
    nearness_range: float = checked(50.0, positive_finite)
    inverse_depth_scale: float = checked(2.0, positive_finite)
    visible_bounds: bool = checked(False, boolean)
    goal_vector: bool = checked(False, boolean)
    action_memory: int = checked(0, int_in(0, 16, "actions"))
    trail: tuple[int, ...] = checked((), _trail)
    trail_scale: float = checked(30.0, positive_finite)
    goal_velocity: bool = checked(False, boolean)
    goal_horizon: float | None = checked(None, _horizon)
    depth_noise: float = checked(0.0, number_in(0.0, 1.0))
    pixel_dropout: float = checked(0.0, number_in(0.0, 0.5))
    gps_noise_std: float = checked(0.0, number_in(0.0, 100.0, "m"))
    odometry_drift: float = checked(0.0, number_in(0.0, 1.0))
    velocity_noise_std: float = checked(0.0, number_in(0.0, 10.0, "m/s"))
    realism: str = checked("ideal", one_of(REALISMS))
    camera: str = checked("first_person", one_of(CAMERAS))
    progress: str = checked("euclidean", one_of(PROGRESS))
    city_workers: int = checked(0, int_in(0, 64, "processes"))
    render_width: int = 320
    render_height: int = 240
    lens: CameraConfig = field(default_factory=CameraConfig)
    flight: FlightConfig = field(default_factory=FlightConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)

    def __post_init__(self) -> None:
        validate(self)
        if self.action_memory and not self.goal_vector:
            raise ValueError("action_memory needs the goal vector, which the actions join; set "
                             "goal_vector=True or action_memory=0")
        if self.trail and not self.goal_vector:
            raise ValueError("trail needs the goal vector, which the trail joins; set "
                             "goal_vector=True or trail=[]")
        if self.goal_horizon is not None and not self.goal_vector:
            raise ValueError("goal_horizon needs the goal vector, whose distance it limits; "
                             "set goal_vector=True or goal_horizon=None")
        if self.goal_velocity and not self.goal_vector:
            raise ValueError("goal_velocity needs the goal vector, which the velocity joins; "
                             "set goal_vector=True or goal_velocity=False")
        for name in FIELD:
            if getattr(self, name) and not self.sensor_applies(name):
                raise ValueError(f"{name} needs {_SENSOR_NEEDS[name]}; leave it at 0 for this "
                                 "observation")
        if self.city_workers and self.episode_draws:
            raise ValueError("city_workers builds the next cities from the state the slot's "
                             "generator has after a reset, but the episodes draw from it "
                             f"({', '.join(self.episode_draws)}), so none would be taken; set "
                             "city_workers=0")
        object.__setattr__(self, "trail", tuple(self.trail))
        CameraConfig(width=self.render_width, height=self.render_height)

    @classmethod
    def options(cls) -> dict[str, Any]:
        """Every keyword :meth:`from_kwargs` takes, with its default."""
        own = {f.name: f.default for f in dataclasses.fields(cls) if f.name not in _PART_TYPES}
        parts = {key: getattr(_PART_TYPES[part](), name)
                 for key, (part, name) in PART_OPTIONS.items()}
        return {**own, **parts}

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> EnvConfig:
        """Build from flat keywords; an unknown one is refused, listing the valid ones, and a
        bad value is refused naming its keyword."""
        valid = cls.options()
        kwargs = drop_retired(kwargs, RETIRED_OPTIONS)
        unknown = sorted(set(kwargs) - set(valid))
        if unknown:
            raise ValueError(f"unknown environment option(s) {unknown}; valid options are "
                             f"{sorted(valid)}")
        own = {k: v for k, v in kwargs.items() if k not in PART_OPTIONS}
        if own.get("realism") == "field":
            probe = cls(**{k: v for k, v in own.items() if k not in FIELD})
            own = {**{k: v for k, v in FIELD.items() if probe.sensor_applies(k)}, **own}
        parts: dict[str, Any] = {}
        for part, kind in _PART_TYPES.items():
            given = {PART_OPTIONS[k][1]: (k, v) for k, v in kwargs.items()
                     if PART_OPTIONS.get(k, ("",))[0] == part}
            try:
                parts[part] = replace(kind(), **{name: v for name, (_, v) in given.items()})
            except ValueError as exc:
                message = str(exc)
                for name, (key, _) in given.items():
                    if message.startswith(f"{name} must"):
                        message = key + message[len(name):]
                raise ValueError(message) from None
        return cls(**own, **parts)

    @property
    def episode_draws(self) -> list[str]:
        """The options on that make an episode's steps draw from its slot's generator (wind
        gusts, position noise, sensor errors); empty when only resets draw."""
        return self.flight.random_options + [n for n in FIELD if getattr(self, n)]

    def sensor_applies(self, name: str) -> bool:
        """Whether the sensor error ``name`` (a key of :data:`uavdqn.envs.sensors.FIELD`) has
        something to act on in this observation."""
        return {"depth_noise": self.observation in ("depth", *DEPTH_BYTES),
                "pixel_dropout": self.observation in ("depth", *DEPTH_BYTES),
                "gps_noise_std": self.goal_vector, "odometry_drift": bool(self.trail),
                "velocity_noise_std": self.goal_velocity}[name]

    @property
    def render_fps(self) -> int:
        """Frames per second of recorded videos: one frame per control period."""
        return max(1, round(1.0 / self.flight.control_period))

    @property
    def max_goal_distance(self) -> float:
        """Upper bound of the goal vector's distance (m)."""
        return 2000.0

    def goal_bounds(self) -> tuple[list[float], list[float]]:
        """(low, high) of the goal vector, the action memory's one-hot entries and the trail
        included."""
        d = self.max_goal_distance
        codes, trail = NUM_ACTIONS * self.action_memory, 3 * len(self.trail)
        velocity = 3 if self.goal_velocity else 0
        return ([0.0, -1.0, -1.0, -d] + [0.0] * codes + [-1.0] * trail
                + [-VELOCITY_CLIP] * velocity,
                [d, 1.0, 1.0, d] + [1.0] * codes + [1.0] * trail + [VELOCITY_CLIP] * velocity)
