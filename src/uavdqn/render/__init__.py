"""The paper's screen and state modules: batched camera ray casting and pixel preprocessing."""

from uavdqn.render.camera import (
    PROJECTIONS,
    CameraConfig,
    ChaseConfig,
    Renderer,
    chase_poses,
    lens_columns,
)
from uavdqn.render.compose import scale_nearest, side_by_side, to_rgb

__all__ = ["PROJECTIONS", "CameraConfig", "ChaseConfig", "Renderer", "chase_poses",
           "lens_columns", "scale_nearest", "side_by_side", "to_rgb"]
