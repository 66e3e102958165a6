"""SE(3) helpers on jaxlie: pose6 <-> SE3, relative transforms, look-at, SLERP, perturbation.

Poses are `T_world_x` transforms. In memory they are `jaxlie.SE3` (wxyz_xyz, shape `(*, 7)`); on
disk and in actions they are 6-vectors `[tx, ty, tz, rx, ry, rz]` with the rotation as an
angle-axis (rotation) vector, as in the paper (§III-B). Every function here broadcasts over
leading batch axes and is jit- and vmap-able.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import jaxlie

__all__ = [
    "as_se3",
    "pose6_to_se3",
    "se3_to_pose6",
    "relative",
    "compose_pose6",
    "look_at",
    "slerp",
    "perturb_rotation",
    "rotation_angle",
    "optical_axis_distance",
]

_EPS = 1e-9


def as_se3(wxyz_xyz: jax.Array) -> jaxlie.SE3:
    """Wraps a `(*, 7)` wxyz_xyz array as a `jaxlie.SE3` (no copy)."""
    return jaxlie.SE3(jnp.asarray(wxyz_xyz))


def pose6_to_se3(pose6: jax.Array) -> jaxlie.SE3:
    """`(*, 6)` [t, angle-axis] -> SE3. The angle-axis is the SO(3) exponential coordinates."""
    pose6 = jnp.asarray(pose6)
    rot = jaxlie.SO3.exp(pose6[..., 3:6])
    return jaxlie.SE3.from_rotation_and_translation(rot, pose6[..., 0:3])


def se3_to_pose6(T: jaxlie.SE3) -> jax.Array:
    """SE3 -> `(*, 6)` [t, angle-axis], with the rotation angle in [0, pi]."""
    return jnp.concatenate([T.translation(), T.rotation().log()], axis=-1)


def relative(T_a: jaxlie.SE3, T_b: jaxlie.SE3) -> jaxlie.SE3:
    """`T_a^-1 T_b`: pose b expressed in frame a (the action from a to b, in a's frame)."""
    return T_a.inverse() @ T_b


def compose_pose6(T_start: jaxlie.SE3, actions6: jax.Array) -> jaxlie.SE3:
    """Integrates relative 6-D actions from a start pose: `E_{i+1} = E_i @ exp(a_i)`.

    Args:
      T_start: pose of shape `(*batch,)` (wxyz_xyz `(*batch, 7)`).
      actions6: `(n, *batch, 6)` relative actions, time first.

    Returns:
      `(n + 1, *batch)` poses, the first being `T_start`.
    """

    def step(T, a6):
        T_next = T @ pose6_to_se3(a6)
        return T_next, T_next.wxyz_xyz

    _, rest = jax.lax.scan(step, T_start, jnp.asarray(actions6))
    return jaxlie.SE3(jnp.concatenate([T_start.wxyz_xyz[None], rest], axis=0))


def look_at(eye: jax.Array, target: jax.Array, up: jax.Array | None = None) -> jaxlie.SE3:
    """Camera pose `T_world_cam` at `eye` looking at `target`, OpenCV convention.

    The camera's +z (optical axis) points at the target, +x to the image right and +y down, so that
    world `up` appears upwards in the image. Where the view direction is parallel to `up`, world +y
    serves as the reference instead, so the result is always a valid rotation.

    Args:
      eye: `(*, 3)` camera centres.
      target: `(*, 3)` points to look at.
      up: `(3,)` or `(*, 3)` world up, default +z.
    """
    eye = jnp.asarray(eye, dtype=jnp.float32)
    target = jnp.asarray(target, dtype=jnp.float32)
    if up is None:
        up = jnp.array([0.0, 0.0, 1.0], dtype=eye.dtype)
    up = jnp.broadcast_to(jnp.asarray(up, dtype=eye.dtype), jnp.broadcast_shapes(eye.shape, target.shape))
    z = target - eye
    z = z / (jnp.linalg.norm(z, axis=-1, keepdims=True) + _EPS)
    x = jnp.cross(z, up)
    norm_x = jnp.linalg.norm(x, axis=-1, keepdims=True)
    alt_up = jnp.broadcast_to(jnp.array([0.0, 1.0, 0.0], dtype=eye.dtype), up.shape)
    x_alt = jnp.cross(z, alt_up)
    degenerate = norm_x < 1e-6
    x = jnp.where(degenerate, x_alt, x)
    x = x / (jnp.linalg.norm(x, axis=-1, keepdims=True) + _EPS)
    y = jnp.cross(z, x)
    R = jnp.stack([x, y, z], axis=-1)  # columns are the camera axes in world coordinates
    rot = jaxlie.SO3.from_matrix(R)
    return jaxlie.SE3.from_rotation_and_translation(rot, jnp.broadcast_to(eye, R.shape[:-1]))


def slerp(T0: jaxlie.SE3, T1: jaxlie.SE3, t: jax.Array) -> jaxlie.SE3:
    """Interpolates poses: SLERP on the rotation, linear on the translation.

    `t` in [0, 1] broadcasts against the poses' batch shape. The rotation moves along the geodesic
    at constant angular speed: `R(t) = R0 exp(t log(R0^-1 R1))`.
    """
    t = jnp.asarray(t, dtype=T0.wxyz_xyz.dtype)
    R0, R1 = T0.rotation(), T1.rotation()
    delta = (R0.inverse() @ R1).log()
    rot = R0 @ jaxlie.SO3.exp(t[..., None] * delta)
    trans = (1.0 - t[..., None]) * T0.translation() + t[..., None] * T1.translation()
    return jaxlie.SE3.from_rotation_and_translation(rot, trans)


def perturb_rotation(key: jax.Array, T: jaxlie.SE3, max_deg: float | jax.Array) -> jaxlie.SE3:
    """Rotates each pose about its own origin by a random rotation of angle at most `max_deg`.

    The axis is uniform on the sphere and the angle uniform in [0, max_deg]; the rotation is applied
    in the pose's local frame, so the position is unchanged.
    """
    batch = T.get_batch_axes()
    k_axis, k_angle = jax.random.split(key)
    axis = jax.random.normal(k_axis, (*batch, 3))
    axis = axis / (jnp.linalg.norm(axis, axis=-1, keepdims=True) + _EPS)
    angle = jax.random.uniform(k_angle, (*batch, 1)) * jnp.deg2rad(max_deg)
    d_rot = jaxlie.SO3.exp(axis * angle)
    return jaxlie.SE3.from_rotation_and_translation(T.rotation() @ d_rot, T.translation())


def rotation_angle(T_a: jaxlie.SE3, T_b: jaxlie.SE3) -> jax.Array:
    """Geodesic angle in radians between the rotations of two poses, shape `(*,)`."""
    return jnp.linalg.norm((T_a.rotation().inverse() @ T_b.rotation()).log(), axis=-1)


def optical_axis_distance(T_world_cam: jaxlie.SE3, point: jax.Array) -> jax.Array:
    """Distance from `point` to the camera's optical axis (the ray along +z), shape `(*,)`.

    Points behind the camera measure to the camera centre, so a camera looking away scores badly.
    """
    c = T_world_cam.translation()
    z = T_world_cam.rotation().as_matrix()[..., :, 2]
    d = jnp.asarray(point) - c
    along = jnp.sum(d * z, axis=-1, keepdims=True)
    perp = d - jnp.maximum(along, 0.0) * z
    return jnp.linalg.norm(perp, axis=-1)
