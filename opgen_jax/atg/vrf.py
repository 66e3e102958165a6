"""View re-focus (VRF): rotate the EEF about its own origin so the wrist camera looks at a point."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import jaxlie

__all__ = ["refocus", "minimal_rotation"]

_EPS = 1e-9


def minimal_rotation(a: jax.Array, b: jax.Array) -> jaxlie.SO3:
    """The smallest rotation taking unit vector `a` to unit vector `b`, `(*, 3)` -> `(*,)`.

    Antiparallel inputs turn by pi about an axis perpendicular to `a`.
    """
    cross = jnp.cross(a, b)
    s = jnp.linalg.norm(cross, axis=-1, keepdims=True)
    c = jnp.sum(a * b, axis=-1, keepdims=True)
    angle = jnp.arctan2(s, c)
    # For antiparallel vectors the cross product vanishes: pick any axis perpendicular to a.
    alt = jnp.cross(a, jnp.where(jnp.abs(a[..., :1]) < 0.9, jnp.array([1.0, 0, 0]), jnp.array([0, 1.0, 0])))
    alt = alt / (jnp.linalg.norm(alt, axis=-1, keepdims=True) + _EPS)
    axis = jnp.where(s > 1e-7, cross / jnp.maximum(s, 1e-12), jnp.where(c < 0, alt, 0.0))
    return jaxlie.SO3.exp(axis * angle)


def refocus(T_world_eef: jaxlie.SE3, target: jax.Array, T_eef_cam: jaxlie.SE3) -> jaxlie.SE3:
    """Keeps the EEF position and rotates the EEF so the camera's optical axis hits `target`.

    Hand-written (no library does it): the camera ray in the EEF frame is `t + s z` (`t`, `z` the
    camera centre and axis); the point of it at distance `d = |target - p|` from the EEF origin,
    `v`, must map onto `target - p`. That fixes the rotation up to a roll about `target - p`; the
    roll is chosen by the smallest rotation from the current orientation, so re-focusing a smooth
    path keeps it smooth. Where `d` is below the camera axis' distance from the EEF origin (a few
    cm, only right at the object) the closest point of the ray is used instead.

    Args:
      T_world_eef: `(*,)` EEF poses.
      target: `(3,)` or `(*, 3)` world point to look at.
      T_eef_cam: the camera calibration (unbatched).

    Returns:
      `(*,)` EEF poses with the same translations.
    """
    t = T_eef_cam.translation()
    z = T_eef_cam.rotation() @ jnp.array([0.0, 0.0, 1.0])
    p = T_world_eef.translation()
    w = jnp.asarray(target) - p
    d = jnp.linalg.norm(w, axis=-1, keepdims=True)
    b = jnp.sum(t * z)
    s = -b + jnp.sqrt(jnp.maximum(b * b - jnp.sum(t * t) + d * d, 0.0))
    v = t + s * z
    R = T_world_eef.rotation()
    a = R @ (v / (jnp.linalg.norm(v, axis=-1, keepdims=True) + _EPS))
    u = w / (d + _EPS)
    return jaxlie.SE3.from_rotation_and_translation(minimal_rotation(a, u) @ R, p)
