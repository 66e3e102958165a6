"""PSNR/SSIM and their azimuth binning on constructed inputs."""

import math

import numpy as np
import pytest
from skimage.metrics import structural_similarity

from opgen_jax.generation import view_metrics
from opgen_jax.generation.metrics import azimuth_bins, psnr, ssim
from opgen_jax.generation.spiral import cameras_on_sphere
from opgen_jax.geometry import Intrinsics


def test_psnr_closed_form():
    a = np.full((2, 8, 8, 3), 100, np.uint8)
    b = a.copy()
    b[0] += 10  # mse 100 -> 10 log10(255^2 / 100)
    p = psnr(b, a)
    assert p[0] == pytest.approx(10 * math.log10(255**2 / 100.0))
    assert p[1] == 100.0  # identical: capped, finite


def test_ssim_matches_skimage_and_is_one_on_identity():
    rng = np.random.default_rng(0)
    a = rng.integers(0, 255, (2, 32, 32, 3), dtype=np.uint8)
    b = np.clip(a.astype(int) + rng.integers(-30, 30, a.shape), 0, 255).astype(np.uint8)
    s = ssim(b, a)
    assert s[0] == pytest.approx(structural_similarity(b[0], a[0], channel_axis=-1, data_range=255))
    assert ssim(a, a) == pytest.approx([1.0, 1.0])


def test_azimuth_bins_centred_on_demo():
    bins, edges = azimuth_bins(np.array([0.0, 22.4, 22.6, -22.4, 180.0, 359.0, 337.6, 337.4]), 8)
    np.testing.assert_array_equal(bins, [0, 0, 1, 0, 4, 0, 0, 7])
    np.testing.assert_allclose(edges, np.arange(9) * 45.0 - 22.5)


def test_view_metrics_per_bin():
    demo_az = 250.0
    rel = np.arange(16) * 22.5 + 5.0  # 2 views per 45° bin, none on a boundary
    center = np.array([0.1, 0.0, 0.05])
    cams = cameras_on_sphere(center, 0.3, np.deg2rad(rel + demo_az), np.full(16, 0.5), Intrinsics.from_fov(60, 16, 16))
    rng = np.random.default_rng(1)
    gt = rng.integers(0, 255, (16, 16, 16, 3), dtype=np.uint8)
    pred = gt.copy()
    bins, _ = azimuth_bins(rel, 8)
    back = bins == 4  # damage only the side opposite the demo
    pred[back] = 255 - pred[back]
    m = view_metrics(pred, gt, np.asarray(cams.poses), center, demo_az, n_bins=8)
    assert m["count_by_azimuth"] == [2] * 8
    assert m["ssim_by_azimuth"][4] < 0.2 and m["ssim_opposite"] == m["ssim_by_azimuth"][4]
    assert all(v == pytest.approx(1.0) for k, v in enumerate(m["ssim_by_azimuth"]) if k != 4)
    assert m["psnr_by_azimuth"][0] == 100.0 and m["psnr_opposite"] < 10
    assert m["ssim"] == pytest.approx(np.mean(ssim(pred, gt)))
    assert len(m["bin_edges_deg"]) == 9 and m["bin_centers_deg"][4] == 180.0


def test_empty_bin_is_nan():
    center = np.zeros(3)
    cams = cameras_on_sphere(center, 0.3, np.deg2rad([0.0, 10.0]), np.full(2, 0.5), Intrinsics.from_fov(60, 8, 8))
    img = np.zeros((2, 8, 8, 3), np.uint8)
    m = view_metrics(img, img, np.asarray(cams.poses), center, 0.0, n_bins=4)
    assert m["count_by_azimuth"] == [2, 0, 0, 0] and np.isnan(m["ssim_by_azimuth"][2])
