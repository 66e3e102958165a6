"""`pcd`: RGB-D back-projection of the input frames, outlier removal, z-buffered splatting (OP-PCD)."""

from __future__ import annotations

import jax
import numpy as np
from scipy.spatial import cKDTree

from opgen_jax.errors import GeneratorError
from opgen_jax.generation.config import PcdConfig
from opgen_jax.generation.protocol import Generator, project
from opgen_jax.generation.registry import register_generator
from opgen_jax.geometry import Cameras, Views
from opgen_jax.geometry.host import pose_to_matrix

__all__ = ["back_project", "remove_outliers", "splat", "make_pcd"]


def back_project(views: Views) -> tuple[np.ndarray, np.ndarray]:
    """World points and colours of every object pixel with a depth (mask and depth > 0).

    Args:
      views: posed views with `depth (N, H, W)` metres along the optical axis.

    Returns:
      points `(P, 3)` float64 world, colours `(P, 3)` uint8.
    """
    if views.depth is None:
        raise GeneratorError("generator 'pcd' needs RGB-D inputs: the demo has no depth (record it with depth)")
    intr = views.cameras.intrinsics
    T = pose_to_matrix(np.asarray(views.cameras.poses))
    depth = np.asarray(views.depth, np.float64)
    sel = np.asarray(views.masks, bool) & (depth > 0)
    n, v, u = np.nonzero(sel)
    z = depth[n, v, u]
    p_cam = np.stack([(u + 0.5 - intr.cx) / intr.fx * z, (v + 0.5 - intr.cy) / intr.fy * z, z], axis=-1)
    pts = np.einsum("pij,pj->pi", T[n, :3, :3], p_cam) + T[n, :3, 3]
    return pts, np.asarray(views.images)[n, v, u]


def remove_outliers(points: np.ndarray, k: int = 8, std_ratio: float = 2.0) -> np.ndarray:
    """Boolean `(P,)` keep-mask of the statistical outlier test: a point is an outlier if its
    mean distance to its `k` nearest neighbours exceeds the mean of that over all points plus
    `std_ratio` standard deviations (as Open3D's `remove_statistical_outlier`)."""
    if len(points) <= k:
        return np.ones(len(points), bool)
    d, _ = cKDTree(points).query(points, k=k + 1)  # the first neighbour is the point itself
    mean_d = d[:, 1:].mean(axis=1)
    return mean_d <= mean_d.mean() + std_ratio * mean_d.std()


def splat(
    points: np.ndarray, colours: np.ndarray, cameras: Cameras, *, radius_px: int = 1,
    background=(1.0, 1.0, 1.0), cameras_per_batch: int = 16,
) -> Views:
    """Z-buffered point splatting: each point covers the `(2r+1)^2` pixels around its projection;
    each pixel shows the nearest point that covers it.

    Hand-written (sort-based scatter-min in numpy) because no kept library splats coloured points
    into many pinhole cameras without a GL context.

    Args:
      points: `(P, 3)` world points.
      colours: `(P, 3)` uint8.
      cameras: `N` cameras.
      radius_px: splat half-size in pixels (0 = one pixel per point).
      background: RGB in [0, 1] of uncovered pixels.
      cameras_per_batch: cameras projected at once (bounds memory).

    Returns:
      `Views` with images `(N, H, W, 3)`, masks (covered pixels), depth (z-buffer, 0 uncovered).
    """
    intr = cameras.intrinsics
    H, W = intr.height, intr.width
    N = len(cameras)
    bg = np.round(np.clip(np.asarray(background, np.float64), 0, 1) * 255).astype(np.uint8)
    images = np.broadcast_to(bg, (N, H, W, 3)).copy()
    depth = np.zeros((N, H, W), np.float32)
    poses = np.asarray(cameras.poses, np.float64)
    offs = np.arange(-radius_px, radius_px + 1)
    dy, dx = [a.reshape(-1) for a in np.meshgrid(offs, offs, indexing="ij")]
    colours = np.asarray(colours, np.uint8)
    for first in range(0, N, cameras_per_batch):
        uv, z = project(points, poses[first:first + cameras_per_batch], intr)  # (n, P, 2), (n, P)
        n = uv.shape[0]
        pu = np.floor(uv[..., 0]).astype(np.int64)[..., None] + dx  # (n, P, S)
        pv = np.floor(uv[..., 1]).astype(np.int64)[..., None] + dy
        zz = np.broadcast_to(z[..., None], pu.shape)
        cam = np.broadcast_to(np.arange(n)[:, None, None], pu.shape)
        pid = np.broadcast_to(np.arange(len(points))[None, :, None], pu.shape)
        ok = (zz > 1e-6) & (pu >= 0) & (pu < W) & (pv >= 0) & (pv < H)
        flat = (cam * H + pv) * W + pu
        flat, zz, pid = flat[ok], zz[ok], pid[ok]
        order = np.lexsort((zz, flat))  # by pixel, nearest first
        flat, zz, pid = flat[order], zz[order], pid[order]
        first_hit = np.concatenate([[True], flat[1:] != flat[:-1]]) if len(flat) else np.zeros(0, bool)
        flat, zz, pid = flat[first_hit], zz[first_hit], pid[first_hit]
        img_b = images[first:first + n].reshape(-1, 3)
        dep_b = depth[first:first + n].reshape(-1)
        img_b[flat] = colours[pid]
        dep_b[flat] = zz
        images[first:first + n] = img_b.reshape(n, H, W, 3)
        depth[first:first + n] = dep_b.reshape(n, H, W)
    return Views(images=images, masks=depth > 0, cameras=cameras, depth=depth)


def pcd_generate(cfg: PcdConfig, background, inputs: Views, queries: Cameras, key: jax.Array) -> Views:
    """Back-project the inputs' object pixels, drop outliers, splat into the queries."""
    del key  # deterministic
    pts, cols = back_project(inputs)
    if len(pts) == 0:
        raise GeneratorError("generator 'pcd': the input frames have no object pixel with depth (masks empty?)")
    keep = remove_outliers(pts, cfg.k_neighbors, cfg.std_ratio)
    return splat(pts[keep], cols[keep], queries, radius_px=cfg.splat_radius_px, background=background)


@register_generator("pcd")
def make_pcd(cfg, *, task=None, device: str | None = None) -> Generator:
    del task, device
    return Generator("pcd", lambda inputs, queries, key: pcd_generate(cfg.pcd, cfg.background, inputs, queries, key))
