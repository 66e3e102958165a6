"""Analytic oracle scene for radiance-field tests: a sphere coloured by its normal, numpy-rendered."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from opgen_jax.geometry import Cameras, Intrinsics, Views, look_at

CENTER = np.array([0.0, 0.0, 0.05])
RADIUS = 0.05
BACKGROUND = (0.0, 0.0, 0.0)


def sphere_colour(normals: np.ndarray) -> np.ndarray:
    """Smooth colour of the surface normal `(..., 3)` -> RGB `(..., 3)`, distinct on every side."""
    n = normals
    return np.stack([
        0.5 + 0.4 * n[..., 0],
        0.5 + 0.4 * n[..., 1],
        0.5 + 0.3 * n[..., 2] + 0.1 * np.sin(6.0 * n[..., 0]),
    ], axis=-1)


def spiral_cameras(n: int, res: int, radius: float = 0.3, fov_deg: float = 40.0,
                   phase: float = 0.0) -> Cameras:
    """`n` cameras on a sphere (Fibonacci spiral, golden-angle offset `phase`) looking at CENTER."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n * 0.9  # avoid the exact poles (look_at's up = +z is singular there)
    phi = np.pi * (3.0 - np.sqrt(5.0)) * np.arange(n) + phase
    r = np.sqrt(1.0 - z * z)
    eyes = CENTER + radius * np.stack([r * np.cos(phi), r * np.sin(phi), z], -1)
    poses = look_at(jnp.asarray(eyes, jnp.float32), jnp.asarray(np.broadcast_to(CENTER, eyes.shape), jnp.float32))
    return Cameras(poses=poses.wxyz_xyz, intrinsics=Intrinsics.from_fov(fov_deg, res, res))


def render_sphere(cameras: Cameras) -> Views:
    """Exact ray-sphere renders (float64) of the scene: images, masks and z-depth."""
    import jaxlie

    intr = cameras.intrinsics
    T = jaxlie.SE3(jnp.asarray(cameras.poses))
    R = np.asarray(T.rotation().as_matrix(), np.float64)  # (N, 3, 3)
    o = np.asarray(T.translation(), np.float64)  # (N, 3)
    u = (np.arange(intr.width) + 0.5 - intr.cx) / intr.fx
    v = (np.arange(intr.height) + 0.5 - intr.cy) / intr.fy
    uu, vv = np.meshgrid(u, v)
    d_cam = np.stack([uu, vv, np.ones_like(uu)], -1)
    d_cam /= np.linalg.norm(d_cam, axis=-1, keepdims=True)
    d = np.einsum("nij,hwj->nhwi", R, d_cam)
    oc = o[:, None, None, :] - CENTER
    b = np.sum(oc * d, -1)
    c = np.sum(oc * oc, -1) - RADIUS**2
    disc = b * b - c
    hit = disc > 0
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    p = o[:, None, None, :] + t[..., None] * d
    nrm = (p - CENTER) / RADIUS
    col = np.where(hit[..., None], sphere_colour(nrm), np.asarray(BACKGROUND))
    depth = np.where(hit, t * d_cam[None, ..., 2], 0.0)
    images = np.clip(np.rint(col * 255.0), 0, 255).astype(np.uint8)
    return Views(images=images, masks=hit, cameras=cameras, depth=depth.astype(np.float32))


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    """PSNR (dB) of float images in [0, 1]."""
    mse = float(np.mean((np.asarray(a, np.float64) - np.asarray(b, np.float64)) ** 2))
    return float(-10.0 * np.log10(max(mse, 1e-12)))
