"""Spiral queries, ring scans and input-frame selection."""

import numpy as np
import pytest

from opgen_jax.demo import Demo
from opgen_jax.errors import DemoError
from opgen_jax.generation import ring_scan, select_input_frames, spiral_queries
from opgen_jax.generation.spiral import azimuth_deg, mean_azimuth_deg
from opgen_jax.geometry import Intrinsics, as_se3, optical_axis_distance

CENTER = np.array([0.02, -0.01, 0.05])
INTR = Intrinsics.from_fov(60, 32, 32)


def _elevation(poses, center):
    d = np.asarray(poses)[:, 4:7] - center
    return np.rad2deg(np.arcsin(d[:, 2] / np.linalg.norm(d, axis=1)))


def test_spiral_looks_at_center_and_covers_the_upper_sphere():
    cams = spiral_queries(CENTER, 0.25, 100, turns=4, min_elevation=10, max_elevation=75, intrinsics=INTR)
    poses = np.asarray(cams.poses)
    assert poses.shape == (100, 7) and len(cams) == 100
    np.testing.assert_allclose(np.asarray(optical_axis_distance(as_se3(poses), CENTER)), 0.0, atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(poses[:, 4:7] - CENTER, axis=1), 0.25, rtol=1e-5)
    el = _elevation(poses, CENTER)
    assert el[0] == pytest.approx(10, abs=1e-3) and el[-1] == pytest.approx(75, abs=1e-3)
    assert np.all(np.diff(el) > 0)  # Archimedean: elevation grows steadily with azimuth
    counts = np.bincount((azimuth_deg(poses, CENTER) // 45).astype(int), minlength=8)
    assert counts.min() >= 6  # every 45° sector is visited on every turn or so
    # evenly spaced in arc length: neighbouring views about equally far apart
    step = np.linalg.norm(np.diff(poses[:, 4:7], axis=0), axis=1)
    assert step.max() / step.min() < 1.3


def test_spiral_start_azimuth_and_single_pose():
    cams = spiral_queries(CENTER, 0.3, 1, start_azimuth=-90.0, min_elevation=20, intrinsics=INTR)
    assert azimuth_deg(cams.poses, CENTER)[0] == pytest.approx(270.0, abs=1e-3)


def test_ring_scan_layout():
    cams = ring_scan(CENTER, 0.3, n_rings=6, per_ring=100, elevation_deg=(10, 75), intrinsics=INTR)
    assert len(cams) == 600
    el = _elevation(cams.poses, CENTER).reshape(6, 100)
    np.testing.assert_allclose(el[:, 0], np.linspace(10, 75, 6), atol=1e-3)
    np.testing.assert_allclose(np.asarray(optical_axis_distance(as_se3(np.asarray(cams.poses)), CENTER)), 0, atol=1e-5)
    assert mean_azimuth_deg(np.asarray(cams.poses)[:1], CENTER) == pytest.approx(0.0, abs=1e-3)


def _demo(T=41, bottleneck=30, empty=()):
    masks = np.zeros((T, 16, 16), bool)
    masks[:, 4:12, 4:12] = True
    for i in empty:
        masks[i] = False
    poses = np.tile(np.array([1.0, 0, 0, 0, 0, 0, 0.3], np.float32), (T, 1))
    return Demo(images=np.zeros((T, 16, 16, 3), np.uint8), masks=masks, depth=None, eef_poses=poses,
                cam_poses=poses, actions=np.zeros((T, 7), np.float32), gripper=np.zeros(T, np.float32),
                intrinsics=Intrinsics.from_fov(60, 16, 16), T_eef_cam=np.array([1.0, 0, 0, 0, 0, 0, 0]),
                object_center=np.zeros(3), bottleneck_index=bottleneck)


def test_select_frames_spread_over_motion_phase():
    idx = select_input_frames(_demo(), 5)
    np.testing.assert_array_equal(idx, [0, 8, 15, 22, 30])  # first to bottleneck, even gaps
    idx = select_input_frames(_demo(empty=range(0, 10)), 5)  # object not yet in view
    assert idx[0] == 10 and idx[-1] == 30 and np.all(np.diff(idx) >= 4)
    assert np.all(idx <= 30)  # never the skill phase


def test_select_frames_few_eligible_and_none():
    idx = select_input_frames(_demo(empty=[i for i in range(31) if i not in (3, 7)]), 5)
    np.testing.assert_array_equal(idx, [3, 7])
    with pytest.raises(DemoError, match="demo.masks"):
        select_input_frames(_demo(empty=range(31)), 5)
