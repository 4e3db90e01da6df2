"""Every option of the uavdqn environments, reachable as ``gymnasium.make(id, **kwargs)``."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from uavdqn.render.camera import MODES, CameraConfig
from uavdqn.sim.config import FlightConfig, RewardConfig
from uavdqn.world.city import City
from uavdqn.world.generator import DIFFICULTIES

CAMERAS = ("first_person", "chase")
ROUTES = ("fixed", "random")
#: The observation images: the renderer's modes plus ``nearness`` (depth as uint8 bytes).
OBSERVATIONS = (*MODES, "nearness")
#: How closer/farther is measured: the straight distance to the destination (the paper) or
#: the planner's remaining path length.
PROGRESS = ("euclidean", "path")


@dataclass(frozen=True)
class EnvConfig:
    """Options of :class:`~uavdqn.envs.UAVCityEnv` and :class:`~uavdqn.envs.UAVVectorEnv`.

    Task:
        city: a :class:`City`, a preset name (``paper``, ``tiny``) or a city file path.
        difficulty: ``easy``/``medium``/``hard`` draws a new random city, start and destination
            every episode (``city`` is then ignored); None keeps ``city``.
        route: ``fixed`` restarts every episode at the city's start (the paper: after a
            collision the UAV restarts at the start point); ``random`` draws a new start and
            destination in the same city each episode.
        max_steps: episode step limit; reaching it truncates.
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
            bytes a replay memory and a convolutional network take, near obstacles brightest).
        nearness_range: the depth (m) at which a ``nearness`` pixel reaches 0.
        goal_vector: add the goal vector (distance m, sin and cos of the bearing to the
            destination relative to the heading, height difference m); the observation is then
            a Dict with keys ``image`` and ``goal``.
        camera: ``first_person`` (the UAV's own camera) or ``chase`` (behind and above).
        width, height, fov_deg, projection, pitch_deg: the camera image and lens (see
            :class:`CameraConfig`; ``projection: cylindrical`` allows a fov up to 360 degrees).
    Flight:
        speed, climb_speed, control_period, yaw_step_deg, uav_radius, dynamics, time_constant,
        max_accel, wind_gust_std, position_noise_std: see :class:`FlightConfig`.
    Reward (the paper's Table 1):
        progress: what ``closer`` and ``farther`` measure: ``euclidean`` (the paper: the
            straight distance to the destination) or ``path`` (the planner's remaining path
            length, its Dijkstra cost-to-go from the UAV's position: moving along a street
            that leads round a building is progress, flying into a dead end is not). Where the
            field has no finite value (inside the inflated clearance of a wall) the step falls
            back to the straight distance.
        reward_closer, reward_farther, reward_collision, reward_destination, reward_idle,
        idle_tolerance: see :class:`RewardConfig`.
    Rendering for people:
        render_width, render_height: size of the chase view in ``render()``.
    """

    city: City | str = "paper"
    difficulty: str | None = None
    route: str = "fixed"
    max_steps: int = 400
    start_jitter: float = 0.0
    yaw_jitter_deg: float = 0.0
    start_on_path: float = 0.0
    observation: str = "gray"
    nearness_range: float = 50.0
    goal_vector: bool = False
    camera: str = "first_person"
    width: int = 84
    height: int = 84
    fov_deg: float = 90.0
    projection: str = "pinhole"
    pitch_deg: float = 0.0
    speed: float = 6.0
    climb_speed: float = 4.0
    control_period: float = 0.5
    yaw_step_deg: float = 30.0
    uav_radius: float = 0.5
    dynamics: str = "kinematic"
    time_constant: float = 0.4
    max_accel: float = 8.0
    wind_gust_std: float = 0.0
    position_noise_std: float = 0.0
    progress: str = "euclidean"
    reward_closer: float = 1.0
    reward_farther: float = -2.0
    reward_collision: float = -20.0
    reward_destination: float = 20.0
    reward_idle: float = 0.0
    idle_tolerance: float = 0.1
    render_width: int = 320
    render_height: int = 240

    def __post_init__(self) -> None:
        if not isinstance(self.city, (City, str)):
            raise ValueError(f"city must be a City, a preset name or a path, got {self.city!r}")
        if self.difficulty is not None and self.difficulty not in DIFFICULTIES:
            raise ValueError(f"difficulty must be one of {sorted(DIFFICULTIES)} or None, "
                             f"got {self.difficulty!r}")
        if self.route not in ROUTES:
            raise ValueError(f"route must be one of {ROUTES}, got {self.route!r}")
        if isinstance(self.max_steps, bool) or not isinstance(self.max_steps, int) \
                or self.max_steps < 1:
            raise ValueError(f"max_steps must be a positive integer, got {self.max_steps!r}")
        for name in ("start_jitter", "yaw_jitter_deg"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if isinstance(self.start_on_path, bool) \
                or not isinstance(self.start_on_path, (int, float)) \
                or not 0 <= self.start_on_path <= 1:
            raise ValueError(f"start_on_path must be a probability in [0, 1], "
                             f"got {self.start_on_path!r}")
        if self.observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {list(OBSERVATIONS)}, "
                             f"got {self.observation!r}")
        if isinstance(self.nearness_range, bool) \
                or not isinstance(self.nearness_range, (int, float)) \
                or not 0 < self.nearness_range < math.inf:
            raise ValueError(f"nearness_range must be a positive number of metres, "
                             f"got {self.nearness_range!r}")
        if self.progress not in PROGRESS:
            raise ValueError(f"progress must be one of {list(PROGRESS)}, got {self.progress!r}")
        if self.camera not in CAMERAS:
            raise ValueError(f"camera must be one of {CAMERAS}, got {self.camera!r}")
        if not isinstance(self.goal_vector, bool):
            raise ValueError(f"goal_vector must be True or False, got {self.goal_vector!r}")
        # Building the parts validates their fields with their own messages.
        self.flight_config()
        self.reward_config()
        self.camera_config()
        CameraConfig(width=self.render_width, height=self.render_height)

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> EnvConfig:
        """Build from keyword arguments; an unknown name gets a message listing the valid ones."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(kwargs) - names)
        if unknown:
            raise TypeError(f"unknown environment option(s) {unknown}; valid options are "
                            f"{sorted(names)}")
        return cls(**kwargs)

    def flight_config(self) -> FlightConfig:
        """The :class:`FlightConfig` these options describe."""
        return FlightConfig(
            speed=self.speed, climb_speed=self.climb_speed, control_period=self.control_period,
            yaw_step_deg=self.yaw_step_deg, radius=self.uav_radius, dynamics=self.dynamics,
            time_constant=self.time_constant, max_accel=self.max_accel,
            wind_gust_std=self.wind_gust_std, position_noise_std=self.position_noise_std)

    def reward_config(self) -> RewardConfig:
        """The :class:`RewardConfig` these options describe."""
        return RewardConfig(
            closer=self.reward_closer, farther=self.reward_farther,
            collision=self.reward_collision, destination=self.reward_destination,
            idle=self.reward_idle, idle_tolerance=self.idle_tolerance)

    def camera_config(self) -> CameraConfig:
        """The agent camera's :class:`CameraConfig`."""
        return CameraConfig(width=self.width, height=self.height, fov_deg=self.fov_deg,
                            projection=self.projection, pitch_deg=self.pitch_deg)

    @property
    def render_fps(self) -> int:
        """Frames per second of recorded videos: one frame per control period."""
        return max(1, round(1.0 / self.control_period))

    @property
    def max_goal_distance(self) -> float:
        """Upper bound of the goal vector's distance (m)."""
        return 2000.0

    def goal_bounds(self) -> tuple[list[float], list[float]]:
        """(low, high) of the goal vector."""
        d = self.max_goal_distance
        return [0.0, -1.0, -1.0, -d], [d, 1.0, 1.0, d]

