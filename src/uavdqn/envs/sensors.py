"""Sensor realism: what a real small UAV's sensors get wrong, as env options (all off by default).

- **Depth camera** (``depth_noise``, ``pixel_dropout``): each pixel's depth is multiplied by
  ``1 + depth_noise * N(0, 1)`` (stereo and time-of-flight errors grow with depth), and a
  fraction ``pixel_dropout`` of pixels returns nothing (read as the far plane, as a stereo
  matcher's holes are).
- **GPS** (``gps_noise_std``): the goal vector is computed from a position estimate that wanders
  around the true one, an Ornstein-Uhlenbeck error of this standard deviation per axis and a
  correlation time of :data:`GPS_TAU` seconds (GNSS errors drift slowly rather than jump).
- **Odometry** (``odometry_drift``): the trail is computed from a dead-reckoned position whose
  error grows by ``odometry_drift`` times N(0, 1) per axis for every metre flown (visual-inertial
  odometry drifts a percent or two of the distance).
- **Velocity** (``velocity_noise_std``): the measured velocity of ``goal_velocity`` gets this much
  Gaussian noise per axis, m/s.

``realism="field"`` turns on :data:`FIELD` (where each applies). Every draw comes from the slot's
own generator, and only for the options that are on, so the defaults draw nothing and a batch
still equals single envs seeded alike.
"""

from __future__ import annotations

import math

import numpy as np

#: Correlation time (s) of the GPS error.
GPS_TAU = 10.0
#: ``realism="field"``: a plausible small-UAV sensor set (a consumer stereo depth camera, a
#: single-band GNSS receiver, visual-inertial odometry), the documented preset.
FIELD = {"depth_noise": 0.05, "pixel_dropout": 0.02, "gps_noise_std": 1.0,
         "odometry_drift": 0.02, "velocity_noise_std": 0.1}
REALISMS = ("ideal", "field")


class SensorErrors:
    """The sensor errors of N episode slots (their state lives here, their draws in the slots'
    generators)."""

    def __init__(self, num: int, depth_noise: float, pixel_dropout: float, gps_noise_std: float,
                 odometry_drift: float, velocity_noise_std: float, period: float) -> None:
        self.depth_noise, self.pixel_dropout = depth_noise, pixel_dropout
        self.gps_std, self.drift, self.velocity_std = gps_noise_std, odometry_drift, \
            velocity_noise_std
        self.gps_decay = math.exp(-period / GPS_TAU)
        self.gps_error = np.zeros((num, 3))
        self.odometry_error = np.zeros((num, 3))

    @property
    def image(self) -> bool:
        """Whether the depth image is perturbed."""
        return self.depth_noise > 0 or self.pixel_dropout > 0

    def reset(self, indices: np.ndarray, rngs: list[np.random.Generator]) -> None:
        """New episodes in slots ``indices``: a fresh GPS error (drawn at its stationary
        spread) and odometry that starts exact."""
        self.odometry_error[indices] = 0.0
        self.gps_error[indices] = 0.0
        if self.gps_std > 0:
            for i in indices:
                self.gps_error[i] = self.gps_std * rngs[i].standard_normal(3)

    def step(self, moved: np.ndarray, rngs: list[np.random.Generator],
             flown: np.ndarray) -> None:
        """Slots ``moved`` flew ``flown`` metres (N,) this step: the GPS error wanders on and
        the odometry drifts by the distance flown."""
        if self.gps_std <= 0 and self.drift <= 0:
            return
        for i in np.flatnonzero(moved):
            if self.gps_std > 0:
                self.gps_error[i] = (self.gps_error[i] * self.gps_decay + self.gps_std
                                     * math.sqrt(1 - self.gps_decay ** 2)
                                     * rngs[i].standard_normal(3))
            if self.drift > 0:
                self.odometry_error[i] += self.drift * flown[i] * rngs[i].standard_normal(3)

    def depth(self, depth: np.ndarray, far: float, rngs: list[np.random.Generator]
              ) -> np.ndarray:
        """Depth images (N, H, W, 1) in metres as the noisy camera sees them."""
        out = depth.copy()
        for i in range(len(out)):
            if self.depth_noise > 0:
                out[i] *= (1.0 + self.depth_noise
                           * rngs[i].standard_normal(out[i].shape)).astype(np.float32)
            if self.pixel_dropout > 0:
                out[i][rngs[i].random(out[i].shape) < self.pixel_dropout] = far
        return np.clip(out, 0.0, far)

    def velocity(self, velocity: np.ndarray, rngs: list[np.random.Generator]) -> np.ndarray:
        """Measured velocities (N, 3) in m/s."""
        if self.velocity_std <= 0:
            return velocity
        return velocity + self.velocity_std * np.stack([r.standard_normal(3) for r in rngs])
