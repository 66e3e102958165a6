"""View-dependent texturing of a generated surface from the posed input frames.

A generator conditioned on real frames (EscherNet in the paper) returns, at a query pose next to an
input pose, nearly that input image. A coloured hull does not: its one colour per vertex averages
the inputs, and its coarse surface misplaces the rim of an open mug by a voxel or two, so its view
at the demo's own bottleneck differs from the frame the demo took there by as much as a few
centimetres of motion change the true view (`opgen_jax.report.depth_signal`).

`view_textured` re-colours each rendered surface pixel from the input frames that see the same
surface point, blended by the angle between the query's and the input's viewing rays at that point,
as in unstructured lumigraph rendering (Buehler et al., SIGGRAPH 2001): at an input pose the result
is that input's pixels; away from every input it fades back to the surface's own colour. Written
here (numpy) because no kept library does projective texturing of a few 64x64 frames onto a
z-buffer; the projection is the generators' `project`, the sampling OpenCV's `remap`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from opgen_jax.geometry import Views
from opgen_jax.geometry.host import pose_to_matrix

__all__ = ["view_textured", "view_silhouetted", "backproject"]


def backproject(depth: np.ndarray, poses: np.ndarray, intrinsics) -> np.ndarray:
    """`(N, H, W)` depth along +z of cameras `(N, 7)` -> `(N, H, W, 3)` world points (pixel centres)."""
    n, y, x = (a.ravel() for a in np.indices(np.shape(depth)))
    return backproject_pixels(depth, n, y, x, poses, intrinsics).reshape(*np.shape(depth), 3)


def backproject_pixels(depth: np.ndarray, n: np.ndarray, y: np.ndarray, x: np.ndarray, poses: np.ndarray,
                      intrinsics) -> np.ndarray:
    """`backproject(depth, poses, intrinsics)[n, y, x]` for the listed pixels only: `(P, 3)` world points."""
    d = np.asarray(depth, np.float64)[n, y, x]
    p_cam = np.stack([(x + 0.5 - intrinsics.cx) / intrinsics.fx * d, (y + 0.5 - intrinsics.cy) / intrinsics.fy * d, d], -1)
    T = pose_to_matrix(np.reshape(np.asarray(poses, np.float64), (-1, 7)))[n]
    return np.einsum("pij,pj->pi", T[:, :3, :3], p_cam) + T[:, :3, 3]


def _ray_weights(points: np.ndarray, to_q: np.ndarray, centre: np.ndarray, ok: np.ndarray, s2: float,
                 max_deg: float) -> np.ndarray:
    """Per point, the weight of the input camera at `centre`: a Gaussian (`s2` = 2 sigma^2, radians)
    in the angle between its ray to the point and the query's (`to_q`, unit), 0 where not `ok` or
    beyond `max_deg`."""
    to_k = centre - points
    to_k /= np.linalg.norm(to_k, axis=1, keepdims=True) + 1e-12
    ang = np.arccos(np.clip(np.sum(to_q * to_k, axis=1), -1.0, 1.0))
    return np.where(ok & (ang <= np.deg2rad(max_deg)), np.exp(-ang ** 2 / s2), 0.0)


def _bilinear(img: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """`(H, W, C)` image sampled bilinearly at `(P, 2)` continuous pixel coordinates (centres at
    +0.5), the border replicated: OpenCV's remap."""
    import cv2

    m = (np.asarray(uv, np.float32) - 0.5).reshape(-1, 2)
    P = len(m)
    # remap's maps must stay under 32767 rows and columns: lay the points out in rows of 4096
    cols = 4096
    m = np.pad(m, ((0, -P % cols), (0, 0))).reshape(-1, cols, 2)
    out = cv2.remap(np.asarray(img, np.float32), m[..., 0], m[..., 1], cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_REPLICATE)
    return out.reshape(-1, out.shape[-1] if out.ndim == 3 else 1)[:P].astype(np.float64)


def fill_off_mask(images: np.ndarray, masks: np.ndarray) -> np.ndarray:
    """`(N, H, W, C)` images with every pixel outside its `(N, H, W)` mask set to the colour of the
    nearest pixel inside it (images with an empty or full mask unchanged)."""
    from scipy import ndimage

    out = np.array(images)
    for k in range(len(out)):
        if masks[k].any() and not masks[k].all():
            _, (iy, ix) = ndimage.distance_transform_edt(~masks[k], return_indices=True)
            out[k] = out[k][iy, ix]
    return out


def view_textured(
    rendered: Views,
    inputs: Views,
    input_depth: np.ndarray,
    *,
    sigma_deg: float = 10.0,
    max_deg: float = 45.0,
    depth_tol: float = 0.01,
    erode_px: int = 1,
    accept_uncovered: bool = False,
) -> np.ndarray:
    """The rendered views re-coloured from the input frames that see each surface point.

    Args:
      rendered: the surface's own views at the queries, with `depth` (0 where nothing) and masks.
      inputs: the posed input frames (images, masks, cameras).
      input_depth: `(K, H, W)` the same surface's depth at the input cameras (its z-buffer there),
        for the visibility test.
      sigma_deg: angular width of an input's weight (Gaussian in the angle between the two rays).
      max_deg: inputs seeing the point at a larger angle from the query's ray give no colour.
      depth_tol: a point is visible in an input if it lies within this (m) of its z-buffer there.
      erode_px: input masks are eroded by this many pixels first (no table colour at the rim).
      accept_uncovered: a point on an input's mask where the surface's own z-buffer there is empty
        counts as visible (`view_silhouetted` puts surface where the surface did not reach).

    Returns:
      `(N, H, W, 3)` uint8: on surface pixels `a * blend + (1 - a) * own`, with `blend` the
      weighted mean of the inputs' colours and `a` the largest input weight (1 at an input's pose);
      elsewhere the rendered pixels unchanged.
    """
    import cv2

    out = np.asarray(rendered.images).astype(np.float64)
    depth = np.asarray(rendered.depth, np.float64)
    surf = np.asarray(rendered.masks, bool) & (depth > 0)
    if not surf.any() or len(inputs) == 0:
        return np.asarray(rendered.images, np.uint8)
    q_poses = np.asarray(rendered.cameras.poses, np.float64)
    n_idx, yy, xx = np.nonzero(surf)
    P = backproject_pixels(depth, n_idx, yy, xx, q_poses, rendered.cameras.intrinsics)  # (P, 3)
    to_q = q_poses[n_idx, 4:7] - P
    to_q /= np.linalg.norm(to_q, axis=1, keepdims=True) + 1e-12
    in_poses = np.asarray(inputs.cameras.poses, np.float64)
    intr = inputs.cameras.intrinsics
    images = np.asarray(inputs.images).astype(np.float64)
    masks = np.asarray(inputs.masks, bool)
    if erode_px > 0:
        k = np.ones((2 * erode_px + 1,) * 2, np.uint8)
        masks = np.stack([cv2.erode(m.astype(np.uint8), k) > 0 for m in masks])
    from opgen_jax.generation.protocol import project

    # Off the mask, each input pixel takes its nearest object pixel's colour: bilinear sampling at the
    # outline then blends object colours only, not the table behind (a 64 px mug's rim is 1-2 px wide).
    images = fill_off_mask(images, masks)

    uv, z = project(P, in_poses, intr)  # (K, P, 2), (K, P)
    H, W = masks.shape[1:]
    num = np.zeros((len(P), 3))
    den = np.zeros(len(P))
    best = np.zeros(len(P))
    s2 = 2.0 * np.deg2rad(sigma_deg) ** 2
    for k in range(len(in_poses)):
        ui = np.floor(uv[k, :, 0]).astype(int)
        vi = np.floor(uv[k, :, 1]).astype(int)
        inside = (z[k] > 0) & (ui >= 0) & (ui < W) & (vi >= 0) & (vi < H)
        ui, vi = np.clip(ui, 0, W - 1), np.clip(vi, 0, H - 1)
        zb = np.asarray(input_depth[k], np.float64)[vi, ui]
        seen = (zb > 0) & (z[k] <= zb + depth_tol)
        if accept_uncovered:
            seen |= zb <= 0
        w = _ray_weights(P, to_q, in_poses[k, 4:7], inside & masks[k, vi, ui] & seen, s2, max_deg)
        if not w.any():
            continue
        c = _bilinear(images[k], uv[k])
        num += w[:, None] * c
        den += w
        best = np.maximum(best, w)
    has = den > 0
    blend = np.where(has[:, None], num / np.maximum(den, 1e-12)[:, None], 0.0)
    own = out[n_idx, yy, xx]
    out[n_idx, yy, xx] = best[:, None] * blend + (1.0 - best[:, None]) * own
    return np.clip(np.round(out), 0, 255).astype(np.uint8)


def view_silhouetted(
    rendered: Views,
    inputs: Views,
    *,
    background=(1.0, 1.0, 1.0),
    sigma_deg: float = 3.0,
    max_deg: float = 45.0,
    band_px: int = 2,
) -> Views:
    """The rendered views with their outline moved to where the input masks put it.

    The surface's silhouette (a smoothed, slightly eroded visual hull's) misses or adds a pixel or
    two along the object's outline, and at 64 px that is most of what separates its view near the
    bottleneck from the true one (experiments/results/2026-12-15_cpu_texture_geometry). Here every
    pixel within `band_px` of the outline is lifted to 3D at the surface's depth (its nearest surface
    pixel's, off the surface), projected into each input, and given that input's mask value there,
    weighted by the angle between the two viewing rays as `view_textured` weights colours. The pixel's
    new coverage is `a * vote + (1 - a) * own`, with `a` the largest weight: at an input's pose the
    outline is that input's mask (the parallax of a wrong depth vanishes there), far from every input
    it is the surface's own. Pixels that lose coverage take `background` and depth 0; pixels that gain
    it take the nearest surface pixel's colour and depth (`view_textured`, run after this with
    `accept_uncovered=True`, re-colours them from the inputs).

    Reads the inputs' masks only (the demonstration's), never the true object.
    """
    import cv2
    from scipy import ndimage

    from opgen_jax.generation.protocol import project

    images = np.array(rendered.images)
    depth = np.array(rendered.depth, np.float64)
    own = np.asarray(rendered.masks, bool) & (depth > 0)
    masks = own.copy()
    if not own.any() or len(inputs) == 0:
        return dataclasses.replace(rendered, masks=masks)
    in_poses = np.asarray(inputs.cameras.poses, np.float64)
    in_masks = np.asarray(inputs.masks, np.float32)
    q_poses = np.asarray(rendered.cameras.poses, np.float64)
    k = np.ones((2 * band_px + 1,) * 2, np.uint8)
    # per view: the band and the depth extended off the surface; then every view's band pixels at once
    d_ext = np.zeros_like(depth)
    near = np.zeros(own.shape, np.int64)  # flat index of each pixel's nearest surface pixel
    band = np.zeros_like(own)
    for n in np.nonzero(own.any(axis=(1, 2)))[0]:
        m8 = own[n].astype(np.uint8)
        band[n] = (cv2.dilate(m8, k) > 0) & ~(cv2.erode(m8, k) > 0)
        _, (iy, ix) = ndimage.distance_transform_edt(~own[n], return_indices=True)
        d_ext[n] = depth[n][iy, ix]  # off the surface: the nearest surface pixel's depth
        near[n] = iy * own.shape[2] + ix
    n_idx, yy, xx = np.nonzero(band)
    X = backproject_pixels(d_ext, n_idx, yy, xx, q_poses, rendered.cameras.intrinsics)  # (P, 3)
    to_q = q_poses[n_idx, 4:7] - X
    to_q /= np.linalg.norm(to_q, axis=1, keepdims=True) + 1e-12
    uv, z = project(X, in_poses, inputs.cameras.intrinsics)  # (K, P, 2), (K, P)
    s2 = 2.0 * np.deg2rad(sigma_deg) ** 2
    H, W = in_masks.shape[1:]
    num = np.zeros(len(X))
    den = np.zeros(len(X))
    best = np.zeros(len(X))
    for j in range(len(in_poses)):
        inside = (z[j] > 0) & (uv[j, :, 0] >= 0) & (uv[j, :, 0] < W) & (uv[j, :, 1] >= 0) & (uv[j, :, 1] < H)
        w = _ray_weights(X, to_q, in_poses[j, 4:7], inside, s2, max_deg)
        if not w.any():
            continue
        num += w * _bilinear(in_masks[j][..., None], uv[j])[:, 0]
        den += w
        best = np.maximum(best, w)
    vote = np.where(den > 0, num / np.maximum(den, 1e-12), 0.0)
    masks[n_idx, yy, xx] = best * vote + (1.0 - best) * own[n_idx, yy, xx] > 0.5
    gained = masks & ~own
    g_n, g_y, g_x = np.nonzero(gained)
    src = near[g_n, g_y, g_x]
    images[g_n, g_y, g_x] = images[g_n, src // own.shape[2], src % own.shape[2]]
    depth[gained] = d_ext[gained]
    lost = own & ~masks
    images[lost] = np.round(np.asarray(background, np.float64) * 255.0).astype(images.dtype)
    depth[lost] = 0.0
    return dataclasses.replace(rendered, images=images, masks=masks, depth=depth.astype(np.asarray(rendered.depth).dtype))


def textured_views(rendered: Views, inputs: Views, input_depth: np.ndarray, **kw) -> Views:
    """`rendered` with its images replaced by `view_textured`'s."""
    return dataclasses.replace(rendered, images=view_textured(rendered, inputs, input_depth, **kw))
