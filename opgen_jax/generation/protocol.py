"""The generator protocol and its helpers: `generate(inputs: Views, queries: Cameras, key) -> Views`.

The registry of named generators is `opgen_jax.generation.registry`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax
import numpy as np

from opgen_jax.geometry import Cameras, Intrinsics, Views
from opgen_jax.geometry.host import pose_to_matrix

__all__ = [
    "Generator",
    "cam_to_world",
    "project",
    "composite",
    "nearest_views",
]


class Generator(NamedTuple):
    """A novel-view generator.

    Attributes:
      name: registry name.
      generate: `generate(inputs, queries, key) -> Views`: from posed input views, the object seen
        from the query cameras. Pure in its arguments (given the generator's config and task).
      any_pose: True if the output views are at the query cameras (oracle, hull, pcd, external);
        False if the generator returns views at cameras of its own, which `Views.cameras` carry
        (scan: its hemisphere; partial: the inputs; eschernet: on the query rays, far enough for
        its field of view, at its fixed intrinsics; zero123pp: its fixed six-view grid).
    """

    name: str
    generate: Callable[[Views, Cameras, jax.Array], Views]
    any_pose: bool = True


def cam_to_world(poses: np.ndarray) -> np.ndarray:
    """`(N, 7)` wxyz_xyz `T_world_cam` -> `(N, 4, 4)` float64 camera-to-world matrices (OpenCV)."""
    return pose_to_matrix(np.asarray(poses, np.float64).reshape(-1, 7))


def project(points: np.ndarray, poses: np.ndarray, intrinsics: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """Pinhole projection of world points into every camera.

    Args:
      points: `(P, 3)` world points.
      poses: `(N, 7)` wxyz_xyz `T_world_cam`.
      intrinsics: shared intrinsics.

    Returns:
      uv `(N, P, 2)` continuous pixel coordinates (pixel centres at integer + 0.5), z `(N, P)`
      depth along the optical axis (<= 0 behind the camera).
    """
    T = pose_to_matrix(np.reshape(poses, (-1, 7)))
    R, t = T[:, :3, :3], T[:, :3, 3]
    p_cam = np.einsum("nji,npj->npi", R, np.asarray(points, np.float64)[None] - t[:, None])
    z = p_cam[..., 2]
    zs = np.where(np.abs(z) < 1e-9, 1e-9, z)
    u = intrinsics.fx * p_cam[..., 0] / zs + intrinsics.cx
    v = intrinsics.fy * p_cam[..., 1] / zs + intrinsics.cy
    return np.stack([u, v], axis=-1), z


def composite(images: np.ndarray, masks: np.ndarray, background=(1.0, 1.0, 1.0)) -> np.ndarray:
    """Object pixels over a constant background: `(N, H, W, 3)` uint8 from images and masks.

    Metrics and figures compare objects this way, because a radiance field (and most generators)
    reproduce the object alone, not the table around it.
    """
    bg = np.round(np.clip(np.asarray(background, np.float64), 0, 1) * 255).astype(np.uint8)
    return np.where(np.asarray(masks, bool)[..., None], np.asarray(images, np.uint8), bg)


def nearest_views(views: Views, cameras: Cameras, center: np.ndarray) -> Views:
    """For each camera, the view whose direction from `center` is closest in angle (a crude
    renderer for generators tied to their own views, e.g. `partial`).

    The chosen images are resized to the cameras' size when they differ.
    """
    import cv2

    c = np.asarray(center, np.float64)
    a = np.asarray(views.cameras.poses, np.float64)[:, 4:7] - c
    b = np.asarray(cameras.poses, np.float64)[:, 4:7] - c
    a /= np.linalg.norm(a, axis=1, keepdims=True) + 1e-12
    b /= np.linalg.norm(b, axis=1, keepdims=True) + 1e-12
    idx = np.argmax(b @ a.T, axis=1)
    imgs, masks = np.asarray(views.images)[idx], np.asarray(views.masks)[idx]
    W, H = cameras.intrinsics.width, cameras.intrinsics.height
    if imgs.shape[1:3] != (H, W):
        imgs = np.stack([cv2.resize(im, (W, H), interpolation=cv2.INTER_AREA) for im in imgs])
        masks = np.stack([cv2.resize(m.astype(np.uint8), (W, H), interpolation=cv2.INTER_NEAREST) > 0 for m in masks])
    return Views(images=imgs, masks=masks, cameras=cameras, depth=None)
