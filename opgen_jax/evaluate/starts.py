"""Evaluation start poses: the Narrow (within ±45° of the demo azimuth) and Omni (outside) sets."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from opgen_jax.errors import ConfigError
from opgen_jax.evaluate.config import START_SETS
from opgen_jax.geometry import aim_cameras, as_se3, perturb_rotation
from opgen_jax.world.task import Task, default_T_eef_cam

__all__ = ["eval_starts", "start_azimuths_deg"]


def eval_starts(
    task: Task,
    n: int,
    which: str = "narrow",
    seed: int = 0,
    *,
    T_eef_cam: np.ndarray | None = None,
    half_width_deg: float = 45.0,
    demo_azimuth_deg: float | None = None,
    perturb_deg: float = 0.0,
) -> np.ndarray:
    """Start EEF poses of one evaluation set, the wrist camera looking at the object centre.

    Positions are uniform in azimuth (inside the set's range), radius and shell area (uniform in
    sin(elevation)) over the task's workspace. The key derives from `seed` and `which` only, so
    every method evaluated with the same seed sees the same starts.

    Args:
      task: the task (workspace, object centre).
      n: number of poses.
      which: "narrow" (azimuth within ±half_width of the demo azimuth) or "omni" (outside).
      seed: start-set seed.
      T_eef_cam: `(7,)` camera calibration, default `default_T_eef_cam()`.
      half_width_deg: half-width of the Narrow fan, degrees.
      demo_azimuth_deg: centre of the Narrow fan; default `task.workspace.demo_azimuth_deg`
        (pass the recorded demo's first-frame azimuth to centre on it exactly).
      perturb_deg: random tilt of each orientation, at most this many degrees.

    Returns:
      `(n, 7)` float64 wxyz_xyz `T_world_eef`.
    """
    if which not in START_SETS:
        raise ConfigError(f"eval start set {which!r} is unknown; use one of {START_SETS}")
    if not (0.0 < half_width_deg < 180.0):
        raise ConfigError(f"eval.narrow_half_width_deg must be in (0, 180), got {half_width_deg}")
    if n < 0:
        raise ConfigError(f"eval.n_starts must be >= 0, got {n}")
    ws = task.workspace
    T_eef_cam = np.asarray(default_T_eef_cam() if T_eef_cam is None else T_eef_cam, np.float64)
    centre_az = ws.demo_azimuth_deg if demo_azimuth_deg is None else float(demo_azimuth_deg)
    key = jax.random.fold_in(jax.random.PRNGKey(seed), START_SETS.index(which))
    k_az, k_r, k_el, k_rot = jax.random.split(key, 4)
    u = np.asarray(jax.random.uniform(k_az, (n,)), np.float64)
    if which == "narrow":
        az = centre_az - half_width_deg + 2.0 * half_width_deg * u
    else:
        az = centre_az + half_width_deg + (360.0 - 2.0 * half_width_deg) * u
    r = np.asarray(jax.random.uniform(k_r, (n,), minval=ws.radius[0], maxval=ws.radius[1]), np.float64)
    s0, s1 = np.sin(np.deg2rad(ws.elevation_deg[0])), np.sin(np.deg2rad(ws.elevation_deg[1]))
    el = np.arcsin(np.asarray(jax.random.uniform(k_el, (n,), minval=s0, maxval=s1), np.float64))
    a = np.deg2rad(az)
    c = np.asarray(task.object_center, np.float64)
    pos = c + r[:, None] * np.stack([np.cos(el) * np.cos(a), np.cos(el) * np.sin(a), np.sin(el)], axis=-1)
    ident = np.broadcast_to(np.array([1.0, 0.0, 0.0, 0.0]), (n, 4))
    poses = aim_cameras(np.concatenate([ident, pos], axis=1), c, T_eef_cam)
    poses[:, 4:7] = pos  # keep the float64 positions
    if perturb_deg > 0 and n:
        rot = perturb_rotation(k_rot, as_se3(jnp.asarray(poses, jnp.float32)), perturb_deg)
        poses[:, :4] = np.asarray(rot.rotation().wxyz, np.float64)
    return poses


def start_azimuths_deg(poses: np.ndarray, object_center: np.ndarray) -> np.ndarray:
    """Azimuth (degrees in (-180, 180], about +z from +x) of `(n, 7)` EEF positions around the centre."""
    d = np.asarray(poses)[:, 4:7] - np.asarray(object_center)[None]
    return np.degrees(np.arctan2(d[:, 1], d[:, 0]))
