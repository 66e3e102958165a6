"""GGMP's render-and-compare pieces: the wrist camera's shell parametrisation (azimuth, elevation,
log radius, roll, pan, tilt) and the image scores of candidate renders against an observation."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np
from scipy.spatial.transform import Rotation

from opgen_jax.geometry import look_at

__all__ = ["camera_from_params", "params_from_camera", "pose_scores"]


# --- camera parametrisation ------------------------------------------------------------------

@jax.jit
def camera_from_params(params: jax.Array, centre: jax.Array) -> jax.Array:
    """Wrist-camera poses from shell parameters.

    The camera sits at `centre + r (cos el cos az, cos el sin az, sin el)`, looks at `centre` with
    world up shown upwards (`look_at`), then turns in its own frame by roll (about +z), pan (about
    +y) and tilt (about +x). Zero roll/pan/tilt is exactly how the evaluation starts are aimed.

    Args:
      params: `(*, 6)` [azimuth, elevation (rad), log radius (log m), roll, pan, tilt (rad)].
      centre: `(3,)` the object centre.

    Returns:
      `(*, 7)` wxyz_xyz `T_world_cam`.
    """
    az, el, logr = params[..., 0], params[..., 1], params[..., 2]
    r = jnp.exp(logr)[..., None]
    d = jnp.stack([jnp.cos(el) * jnp.cos(az), jnp.cos(el) * jnp.sin(az), jnp.sin(el)], axis=-1)
    eye = centre + r * d
    T0 = look_at(eye, jnp.broadcast_to(centre, eye.shape))
    local = (jaxlie.SO3.from_z_radians(params[..., 3]) @ jaxlie.SO3.from_y_radians(params[..., 4])
             @ jaxlie.SO3.from_x_radians(params[..., 5]))
    return jaxlie.SE3.from_rotation_and_translation(T0.rotation() @ local, eye).wxyz_xyz


def params_from_camera(cam_poses: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Inverse of `camera_from_params` for `(n, 7)` camera poses -> `(n, 6)` (numpy, float64)."""
    cam_poses = np.asarray(cam_poses, np.float64).reshape(-1, 7)
    d = cam_poses[:, 4:7] - np.asarray(centre, np.float64)
    r = np.linalg.norm(d, axis=-1)
    az = np.arctan2(d[:, 1], d[:, 0])
    el = np.arcsin(np.clip(d[:, 2] / np.maximum(r, 1e-12), -1.0, 1.0))
    base = np.concatenate([np.stack([az, el, np.log(r)], 1), np.zeros((len(d), 3))], 1)
    T0 = jaxlie.SE3(camera_from_params(jnp.asarray(base, jnp.float32), jnp.asarray(centre, jnp.float32)))
    T = jaxlie.SE3(jnp.asarray(cam_poses, jnp.float32))
    local = np.asarray((T0.rotation().inverse() @ T.rotation()).as_matrix(), np.float64)
    # local = Rz(roll) Ry(pan) Rx(tilt): the intrinsic z-y-x Euler angles of the local rotation.
    roll, pan, tilt = Rotation.from_matrix(local).as_euler("ZYX").T
    return np.stack([az, el, np.log(r), roll, pan, tilt], axis=1)


# --- image scores ------------------------------------------------------------------------------

def _pool(m: jax.Array, k: int) -> jax.Array:
    H, W = m.shape[-2:]
    return m.reshape(*m.shape[:-2], H // k, k, W // k, k).mean(axis=(-3, -1))


def _score_one(obs: jax.Array, cand: jax.Array, threshold: float, colour_weight: float, blur: int) -> jax.Array:
    """Distance of one candidate render `(H, W, 3)` u8 to one observation (lower is better)."""
    o = obs.astype(jnp.float32) / 255.0
    c = cand.astype(jnp.float32) / 255.0
    mo = o.max(axis=-1) > threshold
    mc = c.max(axis=-1) > threshold
    inter = jnp.sum(mo & mc)
    union = jnp.sum(mo | mc)
    iou = jnp.where(union > 0, inter / jnp.maximum(union, 1), 1.0)
    # IoU is flat once the masks stop overlapping; the pooled masks give the search a wider basin.
    coarse = jnp.mean(jnp.abs(_pool(mo.astype(jnp.float32), blur) - _pool(mc.astype(jnp.float32), blur)))
    u = (mo | mc).astype(jnp.float32)
    colour = jnp.sum(jnp.abs(o - c).mean(axis=-1) * u) / jnp.maximum(jnp.sum(u), 1.0)
    return (1.0 - iou) + coarse + colour_weight * colour


@functools.partial(jax.jit, static_argnames=("threshold", "colour_weight", "blur"))
def pose_scores(obs: jax.Array, cands: jax.Array, *, threshold: float = 0.03, colour_weight: float = 0.5,
                blur: int = 4) -> jax.Array:
    """Render-and-compare scores of candidate renders against observations (lower is better).

    Score = (1 - IoU of the object masks) + mean |pooled masks difference| + colour_weight * mean
    absolute colour difference over the union of the masks. Masks are pixels brighter than
    `threshold` (the observations and renders are the object segmented onto black).

    Args:
      obs: `(B, H, W, 3)` uint8 observations.
      cands: `(K, H, W, 3)` uint8 candidates shared by all observations, or `(B, K, H, W, 3)`
        per-observation candidates.
      threshold: mask threshold on the brightest channel, in [0, 1].
      colour_weight: weight of the colour term.
      blur: pooling factor of the coarse mask term (must divide H and W).

    Returns:
      `(B, K)` scores.
    """
    one = functools.partial(_score_one, threshold=threshold, colour_weight=colour_weight, blur=blur)
    per_k = jax.vmap(one, in_axes=(None, 0))
    if cands.ndim == 4:  # shared: loop over observations so memory stays (K, H, W, 3)
        return jax.lax.map(lambda o: per_k(o, cands), obs)
    return jax.vmap(per_k)(obs, cands)
