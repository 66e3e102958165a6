"""A Franka Panda arm in JAX: forward kinematics, geometric Jacobian, damped-least-squares IK.

The `mp_only` and `mp_vrf` variants take their orientations from this arm, and so do `op`'s anchors
before re-focus (see `atg.variants`): a motion planner moves the arm's joints, and the EEF
orientation is whatever the joints give; it does not look at the object. Per trajectory the base
is placed where the arm reaches the start and the goal (`place_base`), the two configurations are
solved (`endpoint_configurations`), and the joints move on the line between them while the TCP
follows the planned path (`joint_path`). Hand-written because no JAX library ships the Panda's
kinematics, and the stage needs it vmapped and jitted over hundreds of paths.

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
    "endpoint_configurations",
    "place_base",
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
# An endpoint counts as reached below this pose error (m, with 0.1 m per rad of orientation).
REACHED = 1e-3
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

    return qs[jnp.argmin(jax.vmap(lambda q: _pose_error(q, T, T_world_base))(qs))]


def _pose_error(q, target: jaxlie.SE3, T_world_base) -> jax.Array:
    """Position error (m) plus 0.1 m per rad of orientation error of the TCP at joints `q`."""
    F = panda_fk(q, T_world_base)
    return jnp.linalg.norm(F.translation() - target.translation()) + 0.1 * jnp.linalg.norm(
        (F.rotation().inverse() @ target.rotation()).log())


def _linear_path_deviation(q0, qg, positions, u, T_world_base) -> jax.Array:
    """Largest distance (m) between the planned positions and the TCP of the joint-space line
    `q0 + u (qg - q0)` at the same arc-length fractions."""
    ql = q0[None] + u[:, None] * (qg - q0)[None]
    p = jax.vmap(lambda q: panda_fk(q, T_world_base).translation())(ql)
    return jnp.max(jnp.linalg.norm(p - positions, axis=-1))


def endpoint_configurations(positions, u, start, goal, T_world_base, *, iters: int, damping: float):
    """The arm's start and goal configurations, as a joint-space planner would take them.

    The start is the best of 8 seeded full-pose IK solutions (`ik_pose`). The goal is solved from
    the start configuration and from the same 8 seeds; of the solutions that reach it (1 mm, with
    0.1 m per rad of orientation), the one whose joint-space line from the start runs nearest the
    planned positions (a goal on another branch of the arm's redundancy makes the joints sweep
    far from the plan: measured on the drill's paths, 55 cm at p90 for the first solution found).

    Returns:
      q0, qg: `(7,)` joints; err: endpoint pose error (m; 0 where both are reached);
      dev: the joint-space line's largest distance from the planned positions (m).
    """
    S, G = jaxlie.SE3(start), jaxlie.SE3(goal)
    q0 = ik_pose(start, T_world_base, iters, damping)
    seeds = jnp.concatenate([q0[None], _seeds(G.translation(), T_world_base)])
    qgs = jax.vmap(lambda q: ik_pose(goal, T_world_base, iters, damping, q_init=q))(seeds)
    eg = jax.vmap(lambda q: _pose_error(q, G, T_world_base))(qgs)
    dev = jax.vmap(lambda q: _linear_path_deviation(q0, q, positions, u, T_world_base))(qgs)
    j = jnp.argmin(jnp.where(eg < REACHED, dev, 10.0 + eg))
    return q0, qgs[j], _pose_error(q0, S, T_world_base) + eg[j], dev[j]


def place_base(positions, u, start, goal, bases, *, iters: int, damping: float):
    """Chooses the arm's base among candidate poses: of those from which the arm reaches both the
    start and the goal, the one whose joint-space line between them runs nearest the planned path;
    if none reaches both, the one that comes closest.

    Args:
      bases: `(m, 7)` candidate base poses.

    Returns:
      base `(7,)`, q0 `(7,)`, qg `(7,)`.
    """
    q0, qg, err, dev = jax.vmap(lambda b: endpoint_configurations(positions, u, start, goal, b, iters=iters,
                                                                  damping=damping))(bases)
    i = jnp.argmin(jnp.where(err < 2 * REACHED, dev, 10.0 + err))
    return bases[i], q0[i], qg[i]


def joint_path(positions, u, q0, qg, T_world_base, *, iters: int, damping: float):
    """Joints along a planned path: the joint-space line from `q0` to `qg`, held on the plan.

    Stands for a planner that moves the arm's joints from the start configuration to the goal's
    and does not look at the object (the paper's "MP only" takes CuRobo's joint-space paths): the
    orientation at arc-length fraction `u` is that of the joints `q0 + u (qg - q0)`. The TCP
    follows the planned (collision-free) positions instead of the line's own: each waypoint takes
    the line's joint increment from the previous waypoint's joints, then `iters` damped-least-
    squares steps towards the planned position and the line's orientation (rotation rows at
    `ROT_WEIGHT` m/rad, so that where both cannot be met the position wins; with 7 joints both
    usually can). The path starts in `q0` and, where the goal is reached, ends in the goal pose.

    An earlier rule (to 2026-12-21) followed the positions with the orientation free and blended
    into the goal's over the last 30 % of the path: it turned the camera 12-20 degrees per step
    there, and missed planned positions by more than 2 cm on about half the paper preset's paths
    (docs/ablations.md).

    Args:
      positions: `(k, 3)` planned waypoints.
      u: `(k,)` their arc-length fractions in [0, 1].
      q0, qg: `(7,)` start and goal configurations (`endpoint_configurations`).
      T_world_base: `(7,)` base pose.

    Returns:
      `(k, 7)` joints.
    """
    qlin = q0[None] + u[:, None] * (qg - q0)[None]
    R_lin = jax.vmap(lambda q: panda_fk(q, T_world_base).rotation().wxyz)(qlin)
    lo, hi = jnp.asarray(PANDA_Q_MIN, q0.dtype), jnp.asarray(PANDA_Q_MAX, q0.dtype)

    def step(q, inp):
        p, R, dq = inp
        q = jnp.clip(q + dq, lo, hi)
        q = jax.lax.fori_loop(0, iters, lambda _, qq: ik_step(qq, p, jaxlie.SO3(R), ROT_WEIGHT, T_world_base,
                                                              damping), q)
        return q, q

    _, qs = jax.lax.scan(step, q0, (positions[1:], R_lin[1:], qlin[1:] - qlin[:-1]))
    return jnp.concatenate([q0[None], qs], axis=0)
