"""Pinhole rays against the projection they must invert; the wrist-camera aim against the optical axis."""

import jax.numpy as jnp
import numpy as np

from opgen_jax.geometry import (
    Intrinsics,
    aim_camera,
    aim_cameras,
    as_se3,
    look_at,
    optical_axis_distance,
    pixel_rays,
)
from opgen_jax.world.task import default_T_eef_cam


def test_pixel_rays_reproject_to_their_pixels():
    intr = Intrinsics.from_fov(60.0, 16, 12)
    T = look_at(jnp.array([0.3, -0.4, 0.5]), jnp.zeros(3))
    o, d = pixel_rays(intr, T.wxyz_xyz)
    assert o.shape == (12, 16, 3) and d.shape == (12, 16, 3)
    np.testing.assert_allclose(np.linalg.norm(np.asarray(d), axis=-1), 1.0, atol=1e-6)
    pts = np.asarray(o + 0.7 * d).reshape(-1, 3)
    p_cam = np.asarray(T.inverse().apply(jnp.asarray(pts)))
    K = intr.as_matrix()
    uv = (K @ p_cam.T).T
    uv = uv[:, :2] / uv[:, 2:]
    vv, uu = np.meshgrid(np.arange(12) + 0.5, np.arange(16) + 0.5, indexing="ij")
    np.testing.assert_allclose(uv, np.stack([uu.ravel(), vv.ravel()], -1), atol=1e-3)


def test_intrinsics_round_trip():
    intr = Intrinsics.from_fov(70.0, 64, 64)
    assert Intrinsics.from_dict(intr.to_dict()) == intr
    assert abs(intr.fx - 32.0 / np.tan(np.deg2rad(35.0))) < 1e-6


def _eef_poses_on_shell(n, centre, seed=0):
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d[:, 2] = np.abs(d[:, 2]) + 0.3  # above the object, as the workspaces are
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    pos = centre + rng.uniform(0.25, 0.45, (n, 1)) * d
    return np.concatenate([np.broadcast_to([1.0, 0.0, 0.0, 0.0], (n, 4)), pos], axis=1)


def test_aim_camera_puts_target_on_the_optical_axis_and_keeps_the_position():
    T_ec = default_T_eef_cam()
    centre = np.array([0.01, -0.02, 0.07])
    for pose in _eef_poses_on_shell(8, centre):
        aimed = aim_camera(pose, centre, T_ec)
        assert aimed.dtype == np.float64
        np.testing.assert_array_equal(aimed[4:], pose[4:])  # rotated about its own origin
        cam = as_se3(jnp.asarray(aimed, jnp.float32)) @ as_se3(jnp.asarray(T_ec, jnp.float32))
        assert float(optical_axis_distance(cam, jnp.asarray(centre, jnp.float32))) < 1e-3
        # the world up shows upwards: the camera's -y (image up) points above the horizon
        up_img = -np.asarray(cam.rotation().as_matrix())[:, 1]
        assert up_img[2] > 0


def test_aim_cameras_batch_equals_one_at_a_time():
    T_ec = default_T_eef_cam()
    centre = np.array([0.0, 0.0, 0.05])
    poses = _eef_poses_on_shell(65, centre, seed=1)  # more than one padded batch of 64
    got = aim_cameras(poses, centre, T_ec)
    ref = np.stack([aim_camera(p, centre, T_ec) for p in poses])
    assert got.shape == (65, 7)
    dots = np.abs(np.sum(ref[:, :4] * got[:, :4], axis=1))  # the same rotation up to the sign
    np.testing.assert_allclose(dots, 1.0, atol=1e-5)
    np.testing.assert_allclose(got[:, 4:], poses[:, 4:], atol=1e-6)  # float32 positions
    assert aim_cameras(np.zeros((0, 7)), centre, T_ec).shape == (0, 7)
