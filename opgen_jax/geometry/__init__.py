"""SE(3) geometry (on jaxlie), pinhole cameras and their aim, and host-side (numpy) pose conversions."""

from opgen_jax.geometry.cameras import (
    Cameras,
    Intrinsics,
    Views,
    aim_camera,
    aim_cameras,
    pixel_rays,
)
from opgen_jax.geometry.host import matrix_to_pose, pose_to_matrix, quat_to_rotation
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
    "aim_camera",
    "aim_cameras",
    "matrix_to_pose",
    "pose_to_matrix",
    "quat_to_rotation",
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
