"""The `Demo` pytree: one wrist-camera demonstration, its labels, and its motion/skill split."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np
from flax import struct

from opgen_jax.geometry import Intrinsics, compose_pose6, relative, se3_to_pose6

__all__ = ["Demo", "segment_bottleneck", "label_actions", "compose_actions", "segment_object", "GRIPPER_RADIUS", "SEGMENT_BACKGROUND"]

# docs/architecture.md §1: the gripper label is 1 ("close / execute the skill") within 1 cm of the bottleneck.
GRIPPER_RADIUS = 0.01
# The policy sees the target object alone on a constant background, as the paper's XMem
# segmentation gives it (§III-B), in training and at test time alike.
SEGMENT_BACKGROUND = (0, 0, 0)


@struct.dataclass
class Demo:
    """One demonstration, T frames at `fps` (layout on disk: docs/extending.md, "Bring your own demonstration").

    Attributes:
      images: `(T, H, W, 3)` uint8 wrist-camera RGB.
      masks: `(T, H, W)` bool target-object masks.
      depth: `(T, H, W)` float32 metres along the optical axis, or None.
      eef_poses: `(T, 7)` wxyz_xyz `T_world_eef` (paper: E_t).
      cam_poses: `(T, 7)` wxyz_xyz `T_world_cam = T_world_eef @ T_eef_cam` (paper: C_t).
      actions: `(T, 7)` `[t, angle-axis of E_t^-1 E_{t+1}, g_t]` in the EEF frame (paper: a_t); the
        last frame's motion part is zero.
      gripper: `(T,)` float32 gripper state, 1 = closed.
      intrinsics: the wrist camera's pinhole intrinsics.
      T_eef_cam: `(7,)` wxyz_xyz camera calibration.
      object_center: `(3,)` target object's centre, world.
      bottleneck_index: index of the first skill-phase frame (the bottleneck); static.
      bottleneck_threshold: EEF-to-object-centre distance (m) that defines the skill phase; static.
      fps: frames per second; static.
      task: task name, "" when unknown; static.
    """

    images: np.ndarray
    masks: np.ndarray
    depth: np.ndarray | None
    eef_poses: np.ndarray
    cam_poses: np.ndarray
    actions: np.ndarray
    gripper: np.ndarray
    intrinsics: Intrinsics
    T_eef_cam: np.ndarray
    object_center: np.ndarray
    bottleneck_index: int = struct.field(pytree_node=False, default=0)
    bottleneck_threshold: float = struct.field(pytree_node=False, default=0.15)
    fps: float = struct.field(pytree_node=False, default=20.0)
    task: str = struct.field(pytree_node=False, default="")

    @property
    def num_frames(self) -> int:
        return int(self.images.shape[0])

    @property
    def bottleneck_pose(self) -> np.ndarray:
        """`(7,)` EEF pose at the bottleneck."""
        return np.asarray(self.eef_poses[self.bottleneck_index])

    @property
    def motion_slice(self) -> slice:
        return slice(0, self.bottleneck_index + 1)

    @property
    def skill_slice(self) -> slice:
        return slice(self.bottleneck_index, self.num_frames)


def segment_bottleneck(eef_poses: np.ndarray, object_center: np.ndarray, threshold: float) -> int:
    """Index of the first frame whose EEF lies within `threshold` of the object centre, or -1.

    The paper (§III-B) splits a demo into motion and skill phases at this "bottleneck".
    """
    d = np.linalg.norm(np.asarray(eef_poses)[:, 4:7] - np.asarray(object_center)[None], axis=-1)
    inside = np.nonzero(d < threshold)[0]
    return int(inside[0]) if inside.size else -1


def label_actions(eef_poses: np.ndarray, gripper: np.ndarray) -> np.ndarray:
    """Actions `a_t = [pose6(E_t^-1 E_{t+1}), g_t]`, computed in float64 (docs/architecture.md §1).

    Args:
      eef_poses: `(T, 7)` wxyz_xyz.
      gripper: `(T,)` gripper labels.

    Returns:
      `(T, 7)` float32; the last row's motion part is zero (there is no next pose).
    """
    with jax.enable_x64(True):
        E = jaxlie.SE3(jnp.asarray(np.asarray(eef_poses, dtype=np.float64)))
        E = jaxlie.SE3(E.wxyz_xyz.at[:, :4].set(E.rotation().normalize().wxyz))
        rel = relative(jaxlie.SE3(E.wxyz_xyz[:-1]), jaxlie.SE3(E.wxyz_xyz[1:]))
        motion = np.asarray(se3_to_pose6(rel))
    motion = np.concatenate([motion, np.zeros((1, 6))], axis=0)
    return np.concatenate([motion, np.asarray(gripper, np.float64)[:, None]], axis=1).astype(np.float32)


def compose_actions(start: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """Integrates `(n, >=6)` actions from a `(7,)` start pose in float64; returns `(n + 1, 7)`."""
    with jax.enable_x64(True):
        T0 = jaxlie.SE3(jnp.asarray(np.asarray(start, np.float64)))
        poses = compose_pose6(T0, jnp.asarray(np.asarray(actions, np.float64)[:, :6]))
        return np.asarray(poses.wxyz_xyz)


def segment_object(images: np.ndarray, masks: np.ndarray, background=SEGMENT_BACKGROUND) -> np.ndarray:
    """`(..., H, W, 3)` uint8 images with every pixel outside `masks` set to `background`."""
    bg = np.asarray(background, np.uint8)
    return np.where(np.asarray(masks)[..., None], np.asarray(images, np.uint8), bg)
