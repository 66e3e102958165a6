"""Pinhole cameras and posed view sets (the input and output of every renderer and generator), and
aiming an EEF's wrist camera at a point."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np
from flax import struct

from opgen_jax.geometry.se3 import look_at

__all__ = ["Intrinsics", "Cameras", "Views", "pixel_rays", "aim_camera", "aim_cameras"]


@struct.dataclass
class Intrinsics:
    """Pinhole intrinsics in pixels (OpenCV convention: pixel centres at integer + 0.5).

    `width` and `height` are static (they fix array shapes under jit).
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int = struct.field(pytree_node=False, default=64)
    height: int = struct.field(pytree_node=False, default=64)

    @classmethod
    def from_fov(cls, fov_deg: float, width: int = 64, height: int = 64) -> Intrinsics:
        """Square pixels with horizontal field of view `fov_deg`, principal point at the centre."""
        f = 0.5 * width / np.tan(0.5 * np.deg2rad(fov_deg))
        return cls(fx=float(f), fy=float(f), cx=width / 2.0, cy=height / 2.0, width=width, height=height)

    def as_matrix(self) -> np.ndarray:
        """3x3 calibration matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def to_dict(self) -> dict:
        return {
            "fx": float(self.fx), "fy": float(self.fy), "cx": float(self.cx), "cy": float(self.cy),
            "width": int(self.width), "height": int(self.height),
        }

    @classmethod
    def from_dict(cls, d: dict) -> Intrinsics:
        return cls(fx=float(d["fx"]), fy=float(d["fy"]), cx=float(d["cx"]), cy=float(d["cy"]),
                   width=int(d["width"]), height=int(d["height"]))


@struct.dataclass
class Cameras:
    """A batch of cameras sharing intrinsics.

    Attributes:
      poses: `(N, 7)` wxyz_xyz `T_world_cam`.
      intrinsics: shared pinhole intrinsics.
    """

    poses: jax.Array
    intrinsics: Intrinsics

    def __len__(self) -> int:
        return int(self.poses.shape[0])


@struct.dataclass
class Views:
    """Posed images of one object.

    Attributes:
      images: `(N, H, W, 3)` uint8 RGB.
      masks: `(N, H, W)` bool object masks.
      cameras: the `N` cameras that took them.
      depth: optional `(N, H, W)` float32 metres along the optical axis (0 where no surface).
    """

    images: jax.Array
    masks: jax.Array
    cameras: Cameras
    depth: jax.Array | None = None

    def __len__(self) -> int:
        return int(self.images.shape[0])


def pixel_rays(intrinsics: Intrinsics, T_world_cam: jax.Array) -> tuple[jax.Array, jax.Array]:
    """World-space ray origins and unit directions through every pixel centre.

    Args:
      intrinsics: camera intrinsics (H, W static).
      T_world_cam: `(*, 7)` wxyz_xyz camera poses.

    Returns:
      origins `(*, H, W, 3)`, directions `(*, H, W, 3)` (unit length), and the rays' z-component in
      the camera frame is folded into the directions so that `depth = t * dir_cam_z`.
    """
    H, W = intrinsics.height, intrinsics.width
    u = (jnp.arange(W, dtype=jnp.float32) + 0.5 - intrinsics.cx) / intrinsics.fx
    v = (jnp.arange(H, dtype=jnp.float32) + 0.5 - intrinsics.cy) / intrinsics.fy
    uu, vv = jnp.meshgrid(u, v)  # (H, W)
    d_cam = jnp.stack([uu, vv, jnp.ones_like(uu)], axis=-1)
    d_cam = d_cam / jnp.linalg.norm(d_cam, axis=-1, keepdims=True)
    T = jaxlie.SE3(jnp.asarray(T_world_cam))
    R = T.rotation().as_matrix()  # (*, 3, 3)
    dirs = jnp.einsum("...ij,hwj->...hwi", R, d_cam)
    origins = jnp.broadcast_to(T.translation()[..., None, None, :], dirs.shape)
    return origins, dirs


def _aim(pose: jax.Array, target: jax.Array, T_eef_cam: jax.Array, iters: int) -> jax.Array:
    """The fixed-point aim of one `(7,)` float32 EEF pose (see `aim_camera`); eager or traced."""
    T_ec = jaxlie.SE3(T_eef_cam)
    for _ in range(iters):
        cam = (jaxlie.SE3(pose) @ T_ec).translation()
        rot = (look_at(cam, target) @ T_ec.inverse()).rotation()
        pose = jnp.concatenate([rot.wxyz, pose[4:7]])
    return pose


@functools.partial(jax.jit, static_argnames="iters")
def _aim_batch(poses: jax.Array, target: jax.Array, T_eef_cam: jax.Array, iters: int = 5) -> jax.Array:
    return jax.vmap(lambda p: _aim(p, target, T_eef_cam, iters))(poses)


def aim_camera(pose: np.ndarray, target: np.ndarray, T_eef_cam: np.ndarray, iters: int = 5) -> np.ndarray:
    """Rotates an EEF pose about its own origin so that its wrist camera looks at `target`, the
    world up shown upwards (`look_at`).

    The camera centre moves with the rotation (it is offset from the EEF origin), so the aim is
    refined by a few fixed-point iterations; 5 bring it well under a millimetre at arm's length.
    Computed in float32 (the position only enters through the camera centre), op by op.

    Args:
      pose: `(7,)` wxyz_xyz `T_world_eef` (only the position matters).
      target: `(3,)` world point.
      T_eef_cam: `(7,)` wrist-camera calibration.
      iters: fixed-point iterations.

    Returns:
      `(7,)` float64 pose: the new rotation, the position as given.
    """
    out = np.array(pose, np.float64)
    aimed = _aim(jnp.asarray(out, jnp.float32), jnp.asarray(np.asarray(target), jnp.float32),
                 jnp.asarray(T_eef_cam, jnp.float32), iters)
    out[:4] = np.asarray(aimed[:4])
    return out


def aim_cameras(poses: np.ndarray, target: np.ndarray, T_eef_cam: np.ndarray) -> np.ndarray:
    """Batched `aim_camera` (the same 5 fixed-point iterations, vmapped and jitted; the batch is
    padded to a multiple of 64 so that every set size shares a compilation).

    Args:
      poses: `(n, 7)` wxyz_xyz EEF poses (only the positions matter).
      target: `(3,)` point the wrist cameras must look at.
      T_eef_cam: `(7,)` calibration.

    Returns:
      `(n, 7)` float64 poses, rotated about their own origins (positions rounded to float32).
    """
    poses = np.asarray(poses, np.float32).reshape(-1, 7)
    n = len(poses)
    if n == 0:
        return np.zeros((0, 7))
    padded = np.concatenate([poses, np.repeat(poses[:1], -n % 64, axis=0)])
    out = _aim_batch(jnp.asarray(padded), jnp.asarray(np.asarray(target, np.float32)),
                     jnp.asarray(np.asarray(T_eef_cam, np.float32)))
    return np.asarray(out, np.float64)[:n]
