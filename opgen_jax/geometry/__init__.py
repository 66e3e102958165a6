"""SE(3) geometry (on jaxlie) and pinhole cameras."""

from opgen_jax.geometry.cameras import Cameras, Intrinsics, Views, pixel_rays
from opgen_jax.geometry.se3 import (
    as_se3,
    compose_pose6,
    look_at,
    optical_axis_distance,
    perturb_rotation,
    pose6_to_se3,
    relative,
    rotation_angle,
    se3_to_pose6,
    slerp,
)

__all__ = [
    "Cameras",
    "Intrinsics",
    "Views",
    "pixel_rays",
    "as_se3",
    "compose_pose6",
    "look_at",
    "optical_axis_distance",
    "perturb_rotation",
    "pose6_to_se3",
    "relative",
    "rotation_angle",
    "se3_to_pose6",
    "slerp",
]
