"""Query and scan camera layouts around the object: the Archimedean spiral (paper §III-C) and rings."""

from __future__ import annotations

import numpy as np

from opgen_jax.geometry import Cameras, Intrinsics, look_at

__all__ = ["spiral_queries", "ring_scan", "azimuth_deg", "mean_azimuth_deg", "cameras_on_sphere"]


def cameras_on_sphere(
    center: np.ndarray, radius: float, azimuth_rad: np.ndarray, elevation_rad: np.ndarray,
    intrinsics: Intrinsics,
) -> Cameras:
    """Cameras at the given spherical angles around `center`, each looking at it (OpenCV axes).

    Args:
      center: `(3,)` world point looked at.
      radius: distance (m) of every camera to `center`.
      azimuth_rad: `(N,)` angle about +z from +x.
      elevation_rad: `(N,)` angle above the horizontal plane through `center`.
      intrinsics: shared intrinsics.

    Returns:
      `N` cameras, poses `(N, 7)` wxyz_xyz.
    """
    c = np.asarray(center, np.float64).reshape(3)
    az = np.asarray(azimuth_rad, np.float64)
    el = np.asarray(elevation_rad, np.float64)
    d = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1)
    eye = c + radius * d
    poses = np.asarray(look_at(eye.astype(np.float32), np.broadcast_to(c, eye.shape).astype(np.float32)).wxyz_xyz)
    return Cameras(poses=poses, intrinsics=intrinsics)


def spiral_queries(
    center: np.ndarray,
    radius: float,
    n: int = 100,
    *,
    turns: float = 4.0,
    min_elevation: float = 10.0,
    max_elevation: float = 75.0,
    start_azimuth: float = 0.0,
    intrinsics: Intrinsics,
) -> Cameras:
    """`n` cameras on an Archimedean spiral over the upper sphere around `center`, looking at it.

    The spiral is Archimedean on the sphere: elevation grows linearly with azimuth (constant
    spacing between successive turns), from `min_elevation` to `max_elevation` over `turns` full
    turns. The poses are spaced evenly in arc length along it (not in azimuth), so the views do
    not crowd at the top where the turns are short.

    Args:
      center: `(3,)` object centre (m).
      radius: camera distance (m).
      n: number of poses (paper: 100).
      turns: full turns of azimuth.
      min_elevation: degrees above the horizontal plane through `center` of the first pose.
      max_elevation: degrees of the last pose (< 90: a camera straight above has no up vector).
      start_azimuth: degrees of the first pose's azimuth (about +z from +x).
      intrinsics: shared intrinsics of the queries.

    Returns:
      `Cameras` with poses `(n, 7)` wxyz_xyz `T_world_cam`.
    """
    s = np.linspace(0.0, 1.0, 4096)
    az = np.deg2rad(start_azimuth) + 2.0 * np.pi * turns * s
    el = np.deg2rad(min_elevation + (max_elevation - min_elevation) * s)
    # arc length on the unit sphere: ds^2 = d_el^2 + cos^2(el) d_az^2
    ds = np.sqrt(np.diff(el) ** 2 + (np.cos(0.5 * (el[1:] + el[:-1])) * np.diff(az)) ** 2)
    arc = np.concatenate([[0.0], np.cumsum(ds)])
    u = np.linspace(0.0, arc[-1], n) if n > 1 else np.zeros(1)
    return cameras_on_sphere(center, radius, np.interp(u, arc, az), np.interp(u, arc, el), intrinsics)


def ring_scan(
    center: np.ndarray,
    radius: float,
    *,
    n_rings: int = 6,
    per_ring: int = 100,
    elevation_deg: tuple[float, float] = (10.0, 75.0),
    intrinsics: Intrinsics,
) -> Cameras:
    """A hemispherical scan: `n_rings` rings of `per_ring` cameras, all looking at `center`.

    Rings are evenly spaced in elevation over `elevation_deg`; every other ring is rotated by half
    an azimuth step so the scan has no azimuthal blind stripes.

    Returns:
      `Cameras` with `n_rings * per_ring` poses, ring by ring from the lowest.
    """
    els = np.linspace(elevation_deg[0], elevation_deg[1], n_rings) if n_rings > 1 else np.array([elevation_deg[0]])
    az, el = [], []
    for i, e in enumerate(els):
        a = 360.0 * (np.arange(per_ring) + 0.5 * (i % 2)) / per_ring
        az.append(a)
        el.append(np.full(per_ring, e))
    return cameras_on_sphere(center, radius, np.deg2rad(np.concatenate(az)), np.deg2rad(np.concatenate(el)), intrinsics)


def azimuth_deg(cam_poses: np.ndarray, center: np.ndarray) -> np.ndarray:
    """`(N,)` azimuth in degrees [0, 360) of each camera centre about `center` (about +z from +x)."""
    p = np.asarray(cam_poses, np.float64).reshape(-1, 7)[:, 4:7] - np.asarray(center, np.float64).reshape(3)
    return np.mod(np.rad2deg(np.arctan2(p[:, 1], p[:, 0])), 360.0)


def mean_azimuth_deg(cam_poses: np.ndarray, center: np.ndarray) -> float:
    """Circular mean azimuth (degrees, [0, 360)) of the cameras about `center`: the demo's side."""
    a = np.deg2rad(azimuth_deg(cam_poses, center))
    return float(np.mod(np.rad2deg(np.arctan2(np.sin(a).mean(), np.cos(a).mean())), 360.0))
