"""Pinhole rays against the projection they must invert."""

import jax.numpy as jnp
import numpy as np

from opgen_jax.geometry import Intrinsics, look_at, pixel_rays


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
