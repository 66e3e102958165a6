"""Pinhole cameras and posed view sets: the input and output of every renderer and generator."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

__all__ = ["Intrinsics", "Cameras", "Views", "pixel_rays"]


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
    import jaxlie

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
