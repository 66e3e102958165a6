"""The object centre estimated from the demonstration alone: rays through the masks' centroids.

A demo's `object_center` attribute is the simulator's truth (it also places the recorded
bottleneck); no method may rely on it. Every method that needs a centre (the generator's
spiral and carving cube, the radiance field's box, the ATG re-focus target and start shell,
GGMP's candidates) calls `estimate_object_center` on what a user with one RGB demo has: the
frames' object masks, the camera poses and the intrinsics.
"""

from __future__ import annotations

import numpy as np

from opgen_jax.errors import DemoError
from opgen_jax.geometry import Cameras, Views

__all__ = ["estimate_object_center", "demo_object_center", "demo_center_axis", "box_masks", "mask_centroid_rays"]


def mask_centroid_rays(masks: np.ndarray, cameras: Cameras, *, min_pixels: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """World rays through the centroid of each non-empty mask.

    Args:
      masks: `(N, H, W)` bool object masks.
      cameras: the `N` posed cameras (OpenCV, wxyz_xyz `T_world_cam`).
      min_pixels: masks with fewer object pixels are skipped.

    Returns:
      origins `(M, 3)`, unit directions `(M, 3)` for the `M` frames kept.
    """
    from opgen_jax.generation.protocol import cam_to_world

    masks = np.asarray(masks, bool)
    T = cam_to_world(np.asarray(cameras.poses))
    K = cameras.intrinsics
    origins, dirs = [], []
    for m, Ti in zip(masks, T, strict=True):
        v, u = np.nonzero(m)
        if len(u) < min_pixels:
            continue
        # pixel centres sit at integer + 0.5 (the projection convention of `project`)
        d_cam = np.array([(u.mean() + 0.5 - K.cx) / K.fx, (v.mean() + 0.5 - K.cy) / K.fy, 1.0])
        d = Ti[:3, :3] @ d_cam
        origins.append(Ti[:3, 3])
        dirs.append(d / np.linalg.norm(d))
    return np.asarray(origins, np.float64).reshape(-1, 3), np.asarray(dirs, np.float64).reshape(-1, 3)


def estimate_object_center(views: Views, *, min_pixels: int = 4) -> np.ndarray:
    """`(3,)` least-squares point nearest to the rays through the masks' centroids.

    The camera looks at the object from several positions along the demo, and each mask's
    centroid lies on a ray that passes close to the object's middle, so the point nearest to all
    of them (closed form: `sum_i (I - d_i d_i^T) (x - o_i) = 0`) is the object's centre as the
    masks see it. Hand-written: it is one 3x3 solve. On the six built-in tasks it lies 1-4 cm from
    the bounding-box centre (the visual centroid of an asymmetric object, e.g. the drill, is not
    its box centre); everything that uses it tolerates that (the carve's cube is wide, the field's
    box wider, the re-focus target only aims the camera).

    Args:
      views: posed views with object masks (RGB, masks, poses and intrinsics only: depth unused).
      min_pixels: frames whose mask has fewer object pixels are skipped.

    Returns:
      `(3,)` float64 world point.

    Raises:
      DemoError: fewer than two frames show the object, or their rays are (nearly) parallel.
    """
    A, b = _ray_system(views, min_pixels)
    return np.linalg.solve(A, b)


def _ray_system(views: Views, min_pixels: int) -> tuple[np.ndarray, np.ndarray]:
    """The normal equations `A x = b` of the point nearest to the mask-centroid rays."""
    o, d = mask_centroid_rays(views.masks, views.cameras, min_pixels=min_pixels)
    if len(o) < 2:
        raise DemoError(f"estimating the object centre needs at least 2 frames whose mask has >= {min_pixels} "
                        f"object pixels; got {len(o)} (check demo.masks)")
    P = np.eye(3)[None] - d[:, :, None] * d[:, None, :]  # (M, 3, 3) projectors orthogonal to each ray
    A, b = P.sum(0), np.einsum("mij,mj->i", P, o)
    w = np.linalg.eigvalsh(A)
    if w[0] < 1e-6 * w[-1]:
        raise DemoError("estimating the object centre: the mask-centroid rays of the demo frames are parallel "
                        "(the camera never moved sideways); record a demo whose camera moves around the object")
    return A, b


RAYS = ("centroid", "box")


def box_masks(masks: np.ndarray) -> np.ndarray:
    """`(N, H, W)` each mask filled out to its bounding box (empty masks stay empty): a filled box's
    centroid is its centre, so `estimate_object_center` on them uses rays through the boxes' centres."""
    masks = np.asarray(masks, bool)
    boxed = np.zeros_like(masks)
    for m, out in zip(masks, boxed, strict=True):
        v, u = np.nonzero(m)
        if len(u):
            out[v.min(): v.max() + 1, u.min(): u.max() + 1] = True
    return boxed


def demo_object_center(demo, *, min_mask_fraction: float = 0.005, rays: str = "centroid") -> np.ndarray:
    """`(3,)` the object centre of a `Demo`, from its motion-phase frames (`estimate_object_center`).

    The motion phase (frames `0 .. bottleneck_index`) is the approach, where the camera sees the
    whole object; frames whose mask covers less than `min_mask_fraction` of the image are skipped.
    `rays`: through each mask's centroid (default) or through its bounding box's centre ("box": the
    same solve on masks filled out to their boxes). The demo's own `object_center` attribute is
    never read.
    """
    return estimate_object_center(_motion_views(demo, min_mask_fraction, rays))


def _motion_views(demo, min_mask_fraction: float, rays: str = "centroid") -> Views:
    if rays not in RAYS:
        raise ValueError(f"rays={rays!r}: expected one of {RAYS}")
    last = int(demo.bottleneck_index) if demo.bottleneck_index > 0 else demo.num_frames - 1
    masks = np.asarray(demo.masks[: last + 1], bool)
    keep = masks.reshape(len(masks), -1).mean(axis=1) >= min_mask_fraction
    if keep.sum() < 2:
        keep = masks.reshape(len(masks), -1).any(axis=1)
    masks = box_masks(masks[keep]) if rays == "box" else masks[keep]
    cams = Cameras(poses=np.asarray(demo.cam_poses[: last + 1], np.float32)[keep], intrinsics=demo.intrinsics)
    return Views(images=np.asarray(demo.images[: last + 1])[keep], masks=masks, cameras=cams, depth=None)


def demo_center_axis(demo, *, min_mask_fraction: float = 0.005, rays: str = "centroid") -> np.ndarray:
    """`(3,)` unit direction along which the demo's rays fix the centre least: the eigenvector of
    the ray system's smallest eigenvalue. A demo that approaches along a narrow arc sees the object
    from nearly one direction. With box-centre rays, most of the estimate's error lies along this
    axis (drill: 3.7 of 4.0 cm); with centroid rays, most lies across it (the visual centroid of an
    asymmetric object is not its box centre). Demo data only; the sign makes the largest component
    positive."""
    A, _ = _ray_system(_motion_views(demo, min_mask_fraction, rays), 4)
    u = np.linalg.eigh(A)[1][:, 0]
    return u * np.sign(u[np.argmax(np.abs(u))])
