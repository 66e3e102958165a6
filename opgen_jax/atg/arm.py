"""A Franka Panda arm in JAX: forward kinematics, geometric Jacobian, damped-least-squares IK.

The `mp_only` and `mp_vrf` variants take their orientations from this arm (see `atg.variants`): a
motion planner moves the arm's joints, and the EEF orientation is whatever the joints give; it
does not look at the object. Hand-written because no JAX library ships the Panda's kinematics,
and the stage needs it vmapped and jitted over hundreds of paths.

Kinematic parameters are Franka's published modified (Craig) Denavit-Hartenberg table
(https://frankaemika.github.io/docs/control_parameters.html, "Denavit-Hartenberg parameters"),
the joint limits are the same page's, the TCP offset (0.1034 m along the flange z, -45 degrees
about it) is the Franka Hand's (franka_ros `franka_description`). tests/atg/test_arm.py checks
the chain against MuJoCo running an MJCF body chain written from MuJoCo Menagerie's
`franka_emika_panda/panda.xml`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np

__all__ = [
    "PANDA_DH",
    "PANDA_Q_MIN",
    "PANDA_Q_MAX",
    "PANDA_Q_READY",
    "PANDA_T_FLANGE_TCP",
    "arm_base_pose",
    "panda_fk",
    "panda_jacobian",
    "ik_step",
    "ik_pose",
    "joint_path",
]

# (a, d, alpha) per joint, Craig's convention: T_{i-1,i} = Rx(alpha) Tx(a) Rz(q_i) Tz(d).
PANDA_DH = np.array(
    [
        [0.0, 0.333, 0.0],
        [0.0, 0.0, -np.pi / 2],
        [0.0, 0.316, np.pi / 2],
        [0.0825, 0.0, np.pi / 2],
        [-0.0825, 0.384, -np.pi / 2],
        [0.0, 0.0, np.pi / 2],
        [0.088, 0.0, np.pi / 2],
    ]
)
PANDA_FLANGE_D = 0.107
PANDA_Q_MIN = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
PANDA_Q_MAX = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
# Franka's "ready" configuration (franka_ros / libfranka examples).
PANDA_Q_READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
# Weight (m per rad) of the orientation rows in the path's IK, below 1 so that the planned position
# wins where both cannot be met.
ROT_WEIGHT = 0.2
# wxyz_xyz: the Franka Hand's TCP in the flange frame.
PANDA_T_FLANGE_TCP = np.array([np.cos(-np.pi / 8), 0.0, 0.0, np.sin(-np.pi / 8), 0.0, 0.0, 0.1034])


def _rx(alpha):
    c, s = jnp.cos(alpha), jnp.sin(alpha)
    return jnp.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _link(a, d, alpha, q):
    c, s = jnp.cos(q), jnp.sin(q)
    rz = jnp.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])
    tx = jnp.eye(4).at[0, 3].set(a)
    tz = jnp.eye(4).at[2, 3].set(d)
    return _rx(alpha) @ tx @ rz @ tz


def arm_base_pose(object_center: jax.Array, base_xy: tuple[float, float], table_height: float) -> jax.Array:
    """`(7,)` wxyz_xyz pose of the arm's base: on the table at `object_center + base_xy`, facing it.

    Args:
      object_center: `(3,)` world object centre.
      base_xy: (x, y) offset of the base from the object centre, world metres.
      table_height: world z of the table top.
    """
    off = jnp.asarray(base_xy, jnp.float32)
    pos = jnp.concatenate([object_center[:2] + off, jnp.full((1,), table_height, jnp.float32)])
    yaw = jnp.arctan2(-off[1], -off[0])  # base +x towards the object
    return jnp.concatenate([jaxlie.SO3.from_z_radians(yaw).wxyz, pos])


def _chain(q: jax.Array, T_world_base: jax.Array):
    """World TCP pose `(4, 4)`, joint axes `(7, 3)` and points on them `(7, 3)`."""
    T = jaxlie.SE3(T_world_base).as_matrix()
    dh = jnp.asarray(PANDA_DH, q.dtype)
    axes, origins = [], []
    for i in range(7):
        T = T @ _link(dh[i, 0], dh[i, 1], dh[i, 2], q[i])
        axes.append(T[:3, 2])
        origins.append(T[:3, 3])
    T = T @ jnp.eye(4).at[2, 3].set(PANDA_FLANGE_D) @ jaxlie.SE3(jnp.asarray(PANDA_T_FLANGE_TCP, q.dtype)).as_matrix()
    return T, jnp.stack(axes), jnp.stack(origins)


def panda_fk(q: jax.Array, T_world_base: jax.Array) -> jaxlie.SE3:
    """World pose of the Panda's TCP for joints `q` `(7,)` (unbatched; vmap for batches).

    Args:
      q: `(7,)` joint angles, rad.
      T_world_base: `(7,)` wxyz_xyz base pose.
    """
    T, _, _ = _chain(q, T_world_base)
    return jaxlie.SE3.from_matrix(T)


def panda_jacobian(q: jax.Array, T_world_base: jax.Array) -> tuple[jaxlie.SE3, jax.Array]:
    """TCP pose and the geometric Jacobian `(6, 7)`: rows linear velocity, then world angular."""
    T, z, o = _chain(q, T_world_base)
    p = T[:3, 3]
    Jv = jnp.cross(z, p - o).T
    return jaxlie.SE3.from_matrix(T), jnp.concatenate([Jv, z.T], axis=0)


def ik_step(q, target_p, target_R: jaxlie.SO3, w_rot, T_world_base, damping: float, max_step: float = 0.2):
    """One damped-least-squares step towards a position and (weight `w_rot`) an orientation.

    `dq = J^T (J J^T + damping^2 I)^-1 e` with the rotation rows scaled by `w_rot`: with
    `w_rot = 0` it is position-only IK, the minimum-norm joint step (the orientation is free and
    changes only as much as the position needs); `w_rot = 1` tracks the full pose. The step is
    capped at `max_step` rad and clipped to the joint limits.

    Returns:
      `(7,)` the new joints.
    """
    T, J = panda_jacobian(q, T_world_base)
    e_p = target_p - T.translation()
    e_r = (target_R @ T.rotation().inverse()).log()
    W = jnp.concatenate([jnp.ones(3), jnp.full((3,), 1.0) * w_rot])
    e = W * jnp.concatenate([e_p, e_r])
    Jw = W[:, None] * J
    dq = Jw.T @ jnp.linalg.solve(Jw @ Jw.T + damping**2 * jnp.eye(6), e)
    dq = dq * jnp.minimum(1.0, max_step / (jnp.max(jnp.abs(dq)) + 1e-9))
    return jnp.clip(q + dq, jnp.asarray(PANDA_Q_MIN, q.dtype), jnp.asarray(PANDA_Q_MAX, q.dtype))


def _seeds(target_p, T_world_base) -> jax.Array:
    """`(8, 7)` deterministic IK seeds: Franka's ready pose with the first joint turned towards the
    target, shoulder, elbow and wrist each in one of two postures (a single seed gets stuck in
    local minima for poses that look back at the base)."""
    local = jaxlie.SE3(T_world_base).inverse() @ target_p
    q1 = jnp.clip(jnp.arctan2(local[1], local[0]), PANDA_Q_MIN[0], PANDA_Q_MAX[0])
    q2, q4, q6 = (a.ravel() for a in np.meshgrid([-np.pi / 4, 0.3], [-3 * np.pi / 4, -1.2], [np.pi / 2, 3.0],
                                                  indexing="ij"))
    q = np.tile(PANDA_Q_READY, (8, 1))
    q[:, 1], q[:, 3], q[:, 5] = q2, q4, q6
    return jnp.asarray(q, jnp.float32).at[:, 0].set(q1)


def ik_pose(target: jax.Array, T_world_base: jax.Array, iters: int, damping: float, q_init=None) -> jax.Array:
    """Full-pose IK by `iters` damped-least-squares steps from `q_init`, or from 8 seeds keeping
    the best (position error + 0.1 m per rad of orientation error).

    Args:
      target: `(7,)` wxyz_xyz TCP pose.
      T_world_base: `(7,)` base pose.

    Returns:
      `(7,)` joints (the closest the iteration got, if the pose is out of reach).
    """
    T = jaxlie.SE3(target)

    def solve(q0):
        return jax.lax.fori_loop(0, iters, lambda _, q: ik_step(q, T.translation(), T.rotation(), 1.0, T_world_base,
                                                                damping), q0)

    if q_init is not None:
        return solve(q_init)
    qs = jax.vmap(solve)(_seeds(T.translation(), T_world_base))

    def err(q):
        F = panda_fk(q, T_world_base)
        return jnp.linalg.norm(F.translation() - T.translation()) + 0.1 * jnp.linalg.norm(
            (F.rotation().inverse() @ T.rotation()).log())

    return qs[jnp.argmin(jax.vmap(err)(qs))]


def joint_path(positions, u, start, goal, T_world_base, *, blend: float, iters: int, start_iters: int, damping: float):
    """Joints along a planned path: position-only IK, warm-started, blending into the goal pose.

    Stands for a planner that optimises joint motion and collisions only: the first configuration
    reaches the start pose; each next one is `iters` minimum-norm IK steps from the previous one
    towards the next waypoint's position (orientation free), except over the last `blend` of the
    path, where each waypoint also removes a share of the remaining orientation error so that it
    decays smoothly (as 1 - smoothstep) to zero: the arm arrives in the goal pose.

    Args:
      positions: `(k, 3)` planned waypoints.
      u: `(k,)` their arc-length fractions in [0, 1].
      start, goal: `(7,)` endpoint poses.
      T_world_base: `(7,)` base pose.

    Returns:
      `(k, 7)` joints.
    """
    q0 = ik_pose(start, T_world_base, start_iters, damping)
    R_goal = jaxlie.SE3(goal).rotation()
    x = jnp.clip((u - (1.0 - blend)) / max(blend, 1e-6), 0.0, 1.0)
    w = x * x * (3.0 - 2.0 * x)
    # Fraction of the remaining orientation error to remove at each waypoint, so that it decays as
    # (1 - w): ramping the IK's rotation weight instead acts like a step (with 4 redundant joints
    # any weight above the damping corrects the whole error at once).
    beta = jnp.where(w[1:] > 0, (w[1:] - w[:-1]) / jnp.maximum(1.0 - w[:-1], 1e-6), 0.0)

    def step(q, inp):
        p, b = inp
        R = panda_fk(q, T_world_base).rotation()
        R_t = R @ jaxlie.SO3.exp(b * (R.inverse() @ R_goal).log())
        # rotation rows at 0.2 m/rad: where both cannot be met, the planned position wins
        on = ROT_WEIGHT * (b > 0).astype(q.dtype)
        q = jax.lax.fori_loop(0, iters, lambda _, qq: ik_step(qq, p, R_t, on, T_world_base, damping), q)
        return q, q

    _, qs = jax.lax.scan(step, q0, (positions[1:], beta))
    return jnp.concatenate([q0[None], qs], axis=0)
