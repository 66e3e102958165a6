"""Host-side (numpy, float64) pose conversions: wxyz_xyz poses <-> 4x4 matrices, for MuJoCo,
the warp renderer and external generators, which take plain arrays rather than `jaxlie.SE3`.

The rotations go through scipy's `Rotation` (it normalises the quaternions, so slightly
denormalised float32 poses are fine); every function broadcasts over leading batch axes.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["quat_to_rotation", "pose_to_matrix", "matrix_to_pose"]


def quat_to_rotation(q_wxyz) -> np.ndarray:
    """`(..., 4)` wxyz quaternions -> `(..., 3, 3)` float64 rotation matrices."""
    q = np.asarray(q_wxyz, np.float64)
    if q.shape[-1] != 4:
        raise ValueError(f"quaternions must have a last axis of 4 (wxyz), got shape {q.shape}")
    flat = q.reshape(-1, 4)
    if len(flat) == 0:
        return np.zeros(q.shape[:-1] + (3, 3))
    return Rotation.from_quat(flat, scalar_first=True).as_matrix().reshape(q.shape[:-1] + (3, 3))


def pose_to_matrix(pose) -> np.ndarray:
    """`(..., 7)` wxyz_xyz poses `T_a_b` -> `(..., 4, 4)` float64 homogeneous transforms.

    Args:
      pose: wxyz quaternion then xyz translation, any leading shape.

    Returns:
      The transforms (last row `[0, 0, 0, 1]`).
    """
    p = np.asarray(pose, np.float64)
    if p.shape[-1] != 7:
        raise ValueError(f"poses must have a last axis of 7 (wxyz_xyz), got shape {p.shape}")
    T = np.zeros(p.shape[:-1] + (4, 4))
    T[..., 3, 3] = 1.0
    T[..., :3, :3] = quat_to_rotation(p[..., :4])
    T[..., :3, 3] = p[..., 4:7]
    return T


def matrix_to_pose(T) -> np.ndarray:
    """`(..., 4, 4)` rigid transforms -> `(..., 7)` float64 wxyz_xyz (scipy's quaternion sign).

    Args:
      T: homogeneous transforms with a rotation in the upper-left block.

    Returns:
      The poses.
    """
    T = np.asarray(T, np.float64)
    if T.shape[-2:] != (4, 4):
        raise ValueError(f"transforms must have shape (..., 4, 4), got {T.shape}")
    R = T[..., :3, :3].reshape(-1, 3, 3)
    q = Rotation.from_matrix(R).as_quat(scalar_first=True) if len(R) else np.zeros((0, 4))
    return np.concatenate([q.reshape(T.shape[:-2] + (4,)), T[..., :3, 3]], -1)
