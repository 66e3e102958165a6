"""The visual simulator: wrist-camera images (and object masks) at any batch of EEF poses."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np
import trimesh

from opgen_jax.errors import ConfigError
from opgen_jax.geometry import Cameras, Intrinsics

__all__ = ["Observation", "Simulator", "RenderFn"]

RenderFn = Callable[[Cameras], Any]
"""`render_fn(cameras) -> images (N, H, W, 3) uint8`, or an object with `.rgb` and `.mask`
(`RenderOutput`), or a tuple `(images, masks)`."""


class Observation(NamedTuple):
    """What the wrist camera sees at a batch of poses.

    Attributes:
      images: `(B, H, W, 3)` uint8.
      masks: `(B, H, W)` bool object masks (exact from the GT renderer, or splatted surface samples
        of the true mesh when the renderer gives none).
    """

    images: np.ndarray
    masks: np.ndarray


@jax.jit
def _camera_poses(eef: jax.Array, T_eef_cam: jax.Array) -> jax.Array:
    return (jaxlie.SE3(eef) @ jaxlie.SE3(T_eef_cam)).wxyz_xyz


class Simulator:
    """Renders wrist views at EEF poses through a fixed calibration `T_eef_cam` and intrinsics.

    Build it with `Simulator.ground_truth(task, ...)` (the warp GT renderer, default) or
    `Simulator.from_render_fn(render_fn, ...)` (e.g. a fitted full-scan radiance field, the paper's
    simulator). `last_poses` holds the EEF poses of the latest `observe` call, so oracle policies
    in tests and sanity checks can read the state the images were taken at.

    Args:
      render_fn: see `RenderFn`.
      T_eef_cam: `(7,)` wxyz_xyz camera calibration.
      intrinsics: wrist-camera intrinsics.
      mask_points: `(P, 3)` world points on the true object's surface, used for the masks when
        `render_fn` returns none; None means such a renderer gives all-False masks.
      name: "gt", "nerf" or anything descriptive (reported).
      device: where the renderer runs (informative).
    """

    def __init__(
        self,
        render_fn: RenderFn,
        T_eef_cam,
        intrinsics: Intrinsics,
        *,
        mask_points: np.ndarray | None = None,
        name: str = "custom",
        device: str | None = None,
    ):
        self.render_fn = render_fn
        self.device = device
        self.T_eef_cam = np.asarray(T_eef_cam, np.float64).reshape(7)
        self.intrinsics = intrinsics
        self.mask_points = None if mask_points is None else np.asarray(mask_points, np.float64).reshape(-1, 3)
        self.name = name
        self.last_poses: np.ndarray | None = None
        self.render_calls = 0

    @classmethod
    def ground_truth(
        cls,
        mesh: trimesh.Trimesh,
        T_eef_cam,
        intrinsics: Intrinsics,
        *,
        device: str | None = None,
        table: bool = True,
    ) -> Simulator:
        """The warp ground-truth renderer of the true object mesh (with the table)."""
        from opgen_jax.world.render import build_scene, render  # needs warp

        scene = build_scene(mesh, table=table, device=device)
        return cls(lambda cams: render(scene, cams), T_eef_cam, intrinsics, name="gt", device=scene.device)

    @classmethod
    def from_render_fn(
        cls,
        render_fn: RenderFn,
        T_eef_cam,
        intrinsics: Intrinsics,
        *,
        mesh: trimesh.Trimesh | None = None,
        n_mask_points: int = 4096,
        seed: int = 0,
        name: str = "nerf",
    ) -> Simulator:
        """Any renderer, e.g. `eval.simulator=nerf`; masks from `n_mask_points` samples of `mesh`."""
        pts = None
        if mesh is not None:
            pts, _ = trimesh.sample.sample_surface_even(mesh, n_mask_points, seed=seed)
        return cls(render_fn, T_eef_cam, intrinsics, mask_points=pts, name=name)

    def cameras(self, eef_poses) -> Cameras:
        """`(B, 7)` EEF poses -> the `B` wrist cameras `T_world_cam = T_world_eef @ T_eef_cam`."""
        eef = jnp.asarray(np.asarray(eef_poses, np.float32))
        return Cameras(poses=_camera_poses(eef, jnp.asarray(self.T_eef_cam, jnp.float32)), intrinsics=self.intrinsics)

    def observe(self, eef_poses) -> Observation:
        """Renders the wrist views at `(B, 7)` EEF poses in ONE render call.

        Returns:
          `Observation` with images `(B, H, W, 3)` uint8 and masks `(B, H, W)` bool.
        """
        eef = np.asarray(eef_poses, np.float64)
        if eef.ndim != 2 or eef.shape[1] != 7:
            raise ValueError(f"Simulator.observe: eef_poses must be (B, 7) wxyz_xyz, got {eef.shape}")
        cams = self.cameras(eef)
        out = self.render_fn(cams)
        self.render_calls += 1
        self.last_poses = eef.copy()
        if hasattr(out, "rgb"):
            images, masks = out.rgb, getattr(out, "mask", None)
        elif isinstance(out, tuple):
            images, masks = out
        else:
            images, masks = out, None
        images = np.asarray(images)
        H, W = self.intrinsics.height, self.intrinsics.width
        if images.shape != (len(eef), H, W, 3) or images.dtype != np.uint8:
            raise ConfigError(
                f"simulator {self.name!r}: render_fn must return uint8 images of shape {(len(eef), H, W, 3)}, "
                f"got {images.dtype} {images.shape}"
            )
        masks = self._splat_masks(np.asarray(cams.poses)) if masks is None else np.asarray(masks, bool)
        return Observation(images=images, masks=masks)

    def _splat_masks(self, cam_poses: np.ndarray) -> np.ndarray:
        """Masks as the pixels hit by projected surface samples (no occlusion needed: one object)."""
        B, H, W = len(cam_poses), self.intrinsics.height, self.intrinsics.width
        masks = np.zeros((B, H, W), bool)
        if self.mask_points is None or B == 0:
            return masks
        T = jaxlie.SE3(jnp.asarray(cam_poses, jnp.float32))
        p_cam = np.asarray(jax.vmap(lambda t: t.inverse() @ jnp.asarray(self.mask_points, jnp.float32))(T))
        z = p_cam[..., 2]
        k = self.intrinsics
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.floor(k.fx * p_cam[..., 0] / z + k.cx)
            v = np.floor(k.fy * p_cam[..., 1] / z + k.cy)
        ok = (z > 1e-3) & (u >= 0) & (u < W) & (v >= 0) & (v < H)
        b = np.broadcast_to(np.arange(B)[:, None], z.shape)
        masks[b[ok], v[ok].astype(int), u[ok].astype(int)] = True
        return masks
