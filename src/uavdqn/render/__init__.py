"""The paper's screen and state modules: batched camera ray casting and pixel preprocessing."""

from uavdqn.render.camera import CameraConfig, ChaseConfig, Renderer, chase_poses
from uavdqn.render.compose import scale_nearest, side_by_side, to_rgb

__all__ = ["CameraConfig", "ChaseConfig", "Renderer", "chase_poses", "scale_nearest",
           "side_by_side", "to_rgb"]
