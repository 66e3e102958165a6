"""View-quality metrics: PSNR and SSIM against GT views, overall and per azimuth bin around the demo."""

from __future__ import annotations

import numpy as np
from skimage.metrics import structural_similarity

from opgen_jax.generation.spiral import azimuth_deg

__all__ = ["psnr", "ssim", "ssim_object", "azimuth_bins", "view_metrics"]

_MAX_PSNR = 100.0  # identical images: finite, so JSON stays numeric


def psnr(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """`(N,)` PSNR in dB of uint8 images `(N, H, W, 3)` (peak 255; capped at 100 dB)."""
    d = np.asarray(pred, np.float64) - np.asarray(gt, np.float64)
    mse = np.mean(d.reshape(d.shape[0], -1) ** 2, axis=1)
    with np.errstate(divide="ignore"):
        val = 10.0 * np.log10(255.0**2 / mse)
    return np.minimum(val, _MAX_PSNR)


def ssim(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """`(N,)` SSIM (scikit-image, Gaussian-free 7x7 windows, RGB as channels) of uint8 images."""
    pred, gt = np.asarray(pred, np.uint8), np.asarray(gt, np.uint8)
    win = min(7, pred.shape[1], pred.shape[2])
    win -= 1 - win % 2  # odd
    return np.array([
        structural_similarity(p, g, channel_axis=-1, data_range=255, win_size=win) for p, g in zip(pred, gt, strict=True)
    ])


def ssim_object(pred: np.ndarray, gt: np.ndarray, pred_masks: np.ndarray, gt_masks: np.ndarray,
                dilate_px: int = 2) -> np.ndarray:
    """`(N,)` mean of the SSIM map over the union of both object masks (dilated by `dilate_px`).

    Full-image SSIM rewards an empty render of a small object (the background matches); this
    one only scores where either image shows the object. A pair of empty masks scores NaN.
    """
    import cv2

    pred, gt = np.asarray(pred, np.uint8), np.asarray(gt, np.uint8)
    win = min(7, pred.shape[1], pred.shape[2])
    win -= 1 - win % 2
    k = np.ones((2 * dilate_px + 1,) * 2, np.uint8)
    out = []
    for p, g, mp, mg in zip(pred, gt, pred_masks, gt_masks, strict=True):
        _, smap = structural_similarity(p, g, channel_axis=-1, data_range=255, win_size=win, full=True)
        union = cv2.dilate((np.asarray(mp, bool) | np.asarray(mg, bool)).astype(np.uint8), k) > 0
        out.append(float(smap.mean(axis=-1)[union].mean()) if union.any() else float("nan"))
    return np.array(out)


def azimuth_bins(rel_azimuth_deg: np.ndarray, n_bins: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Bin index of each relative azimuth; bin 0 is centred on 0° (the demo's side).

    Returns:
      bins `(N,)` int in [0, n_bins), edges `(n_bins + 1,)` degrees from `-w/2` to `360 - w/2`.
    """
    w = 360.0 / n_bins
    rel = np.mod(np.asarray(rel_azimuth_deg, np.float64) + 0.5 * w, 360.0)
    bins = np.minimum((rel // w).astype(np.int64), n_bins - 1)
    return bins, np.arange(n_bins + 1) * w - 0.5 * w


def view_metrics(
    pred_images: np.ndarray,
    gt_images: np.ndarray,
    cam_poses: np.ndarray,
    object_center: np.ndarray,
    demo_azimuth_deg: float,
    n_bins: int = 8,
    *,
    pred_masks: np.ndarray | None = None,
    gt_masks: np.ndarray | None = None,
) -> dict:
    """PSNR and SSIM of predicted vs GT views, overall and per azimuth bin relative to the demo.

    Azimuths are of the camera centres about `object_center` (about +z from +x), taken relative to
    `demo_azimuth_deg`; bin k covers `[k w - w/2, k w + w/2)` with `w = 360 / n_bins`, so bin 0 is
    the demo's side and bin `n_bins // 2` the opposite side. Empty bins are NaN.

    Args:
      pred_images: `(N, H, W, 3)` uint8.
      gt_images: `(N, H, W, 3)` uint8.
      cam_poses: `(N, 7)` wxyz_xyz poses of the views.
      object_center: `(3,)` world.
      demo_azimuth_deg: azimuth of the demo's view direction (degrees).
      n_bins: number of azimuth bins.
      pred_masks, gt_masks: optional `(N, H, W)` object masks; with both, the result also has
        `ssim_object`, `ssim_object_by_azimuth` and `ssim_object_opposite` (`ssim_object`).

    Returns:
      dict with `psnr`, `ssim` (means over views), `psnr_by_azimuth`, `ssim_by_azimuth` (lists of
      `n_bins`), `count_by_azimuth`, `bin_edges_deg` (`n_bins + 1`), `bin_centers_deg`,
      `ssim_opposite`, `psnr_opposite` (the bin centred on 180°, when `n_bins` is even), `n_views`.
    """
    pred_images, gt_images = np.asarray(pred_images), np.asarray(gt_images)
    if pred_images.shape != gt_images.shape:
        raise ValueError(f"pred_images {pred_images.shape} and gt_images {gt_images.shape} differ in shape")
    p, s = psnr(pred_images, gt_images), ssim(pred_images, gt_images)
    rel = azimuth_deg(cam_poses, object_center) - float(demo_azimuth_deg)
    bins, edges = azimuth_bins(rel, n_bins)
    counts = np.bincount(bins, minlength=n_bins)

    def by_bin(x):
        return [float(x[bins == k].mean()) if counts[k] else float("nan") for k in range(n_bins)]

    out = {
        "psnr": float(p.mean()),
        "ssim": float(s.mean()),
        "psnr_by_azimuth": by_bin(p),
        "ssim_by_azimuth": by_bin(s),
        "count_by_azimuth": counts.tolist(),
        "bin_edges_deg": edges.tolist(),
        "bin_centers_deg": (edges[:-1] + 0.5 * (360.0 / n_bins)).tolist(),
        "n_views": int(len(p)),
    }
    if pred_masks is not None and gt_masks is not None:
        so = ssim_object(pred_images, gt_images, pred_masks, gt_masks)
        out["ssim_object"] = float(np.nanmean(so)) if np.isfinite(so).any() else float("nan")
        out["ssim_object_by_azimuth"] = [
            float(np.nanmean(so[bins == k])) if np.isfinite(so[bins == k]).any() else float("nan") for k in range(n_bins)]
        if n_bins % 2 == 0:
            out["ssim_object_opposite"] = out["ssim_object_by_azimuth"][n_bins // 2]
    if n_bins % 2 == 0:
        out["ssim_opposite"] = out["ssim_by_azimuth"][n_bins // 2]
        out["psnr_opposite"] = out["psnr_by_azimuth"][n_bins // 2]
    return out

