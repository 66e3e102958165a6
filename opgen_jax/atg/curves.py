"""A trajectory as a curve in arc length: anchors, orientation rules, resampling to K points.

A trajectory is a continuous curve in arc length `s` in [0, L]: positions interpolate the planned
waypoints linearly; orientations come from the variant's rule (see `atg.variants`). Resampling
places `n_j` points uniformly in arc length on trajectory `j`, with `n_j` proportional to its
length and `sum n_j = K`: one step length for all trajectories. Everything is fixed-shape and
vmapped (no Python loop over trajectories).
"""

from __future__ import annotations

import functools

import flax.struct
import jax
import jax.numpy as jnp
import jaxlie

from opgen_jax.atg.arm import arm_base_pose, joint_path, panda_fk, place_base
from opgen_jax.atg.config import ATGConfig
from opgen_jax.atg.planner import PlanContext, PlanResult
from opgen_jax.atg.variants import VariantSpec
from opgen_jax.atg.vrf import refocus
from opgen_jax.geometry import perturb_rotation

__all__ = [
    "TrajCurve",
    "make_curve",
    "eval_curve",
    "allocate_points",
    "resample",
    "batch_curves",
    "check_poses",
    "anchor_positions",
    "arm_residuals",
    "arm_waypoint_rotations",
    "geodesic_rotation",
]


@flax.struct.dataclass
class TrajCurve:
    """One trajectory as a curve in arc length (see module docstring).

    Attributes:
      positions: `(k, 3)` waypoints.
      cum: `(k,)` arc length at each waypoint; `cum[-1]` is the length L.
      start, goal: `(7,)` endpoint poses.
      key_s: `(A + 2,)` arc lengths of start, anchors, goal.
      key_rot: `(A + 2, 4)` wxyz orientations there (anchors already re-focused/perturbed).
      point_key: PRNG key of per-point perturbations (`mp_vrf`).
      joints: `(k, 7)` the arm's joints at the waypoints ("arm" rule; zeros otherwise).
      arm_fix: `(2, 3)` body-frame rotations (log) taking the arm's orientation at the start / the
        goal onto the start / goal pose; zero where the arm reaches them.
      base: `(7,)` the arm's base pose.
    """

    positions: jax.Array
    cum: jax.Array
    start: jax.Array
    goal: jax.Array
    key_s: jax.Array
    key_rot: jax.Array
    point_key: jax.Array
    joints: jax.Array
    arm_fix: jax.Array
    base: jax.Array

    @property
    def length(self) -> jax.Array:
        return self.cum[-1]


def _lerp_rows(a: jax.Array, tau: jax.Array) -> jax.Array:
    """Row interpolation of `(k, d)` at fractional index `tau` (scalar)."""
    k = a.shape[0]
    i0 = jnp.clip(jnp.floor(tau).astype(jnp.int32), 0, k - 2)
    f = tau - i0
    return (1.0 - f) * a[i0] + f * a[i0 + 1]


def _tau(curve: TrajCurve, s) -> jax.Array:
    """Fractional waypoint index at arc length `s`."""
    k = curve.positions.shape[0]
    return jnp.interp(s, curve.cum, jnp.arange(k, dtype=curve.cum.dtype))


def geodesic_rotation(start, goal, u) -> jaxlie.SO3:
    """The start-goal geodesic (SLERP) at fraction `u` in [0, 1]: `R0 exp(u log(R0^-1 R1))`.

    Args:
      start, goal: `(*, 7)` wxyz_xyz poses (broadcast against `u`'s leading axes).
      u: `(*, 1)` fractions.
    """
    R0, R1 = jaxlie.SO3(start[..., :4]), jaxlie.SO3(goal[..., :4])
    return R0 @ jaxlie.SO3.exp(u * (R0.inverse() @ R1).log())


def _arm_rotation(curve: TrajCurve, s) -> jaxlie.SO3:
    """The arm's orientation at arc length `s`: joints interpolated linearly, through the FK.

    The endpoint fix (zero where the arm reaches the start and goal poses) is spread linearly in
    arc length, so the curve still starts at the sampled start and ends at the goal.
    """
    q = _lerp_rows(curve.joints, _tau(curve, s))
    u = s / jnp.maximum(curve.length, 1e-9)
    fix = (1.0 - u) * curve.arm_fix[0] + u * curve.arm_fix[1]
    return panda_fk(q, curve.base).rotation() @ jaxlie.SO3.exp(fix)


def arm_bases(target, start_position, cfg: ATGConfig) -> jax.Array:
    """`(m, 7)` candidate poses of the arm's base for one trajectory (`cfg.arm_base`).

    "auto": on the table `cfg.arm_base_distance` from the object centre, at each of
    `cfg.arm_base_azimuths_deg` from the start's azimuth about it, facing the object. A fixed base
    cannot reach a shell of starts all round the object with the camera on it (measured with the
    base 0.3 m in front: 22 of 200 mug starts out of reach, on both the near and the far side);
    a real experiment turns the object in front of the arm instead, and in the object's frame
    that is the base turning with the start. "fixed": the one base at `cfg.arm_base_xy`.
    """
    if cfg.arm_base == "fixed":
        return arm_base_pose(target, cfg.arm_base_xy, cfg.table_height)[None]
    az = jnp.arctan2(start_position[1] - target[1], start_position[0] - target[0])
    a = az + jnp.deg2rad(jnp.asarray(cfg.arm_base_azimuths_deg, jnp.float32))
    off = cfg.arm_base_distance * jnp.stack([jnp.cos(a), jnp.sin(a)], axis=-1)
    return jax.vmap(lambda o: arm_base_pose(target, o, cfg.table_height))(off)


def _arm(positions, cum, start, goal, cfg: ATGConfig, ctx: PlanContext):
    """Joints, endpoint fix and base of the "arm" rule (see `atg.arm.joint_path`)."""
    u = cum / jnp.maximum(cum[-1], 1e-9)
    base, q0, qg = place_base(positions, u, start, goal, arm_bases(ctx.target, positions[0], cfg),
                              iters=cfg.arm_start_iters, damping=cfg.arm_damping)
    q = joint_path(positions, u, q0, qg, base, iters=cfg.arm_iters, damping=cfg.arm_damping)
    R_s = panda_fk(q[0], base).rotation()
    R_g = panda_fk(q[-1], base).rotation()
    fix = jnp.stack([(R_s.inverse() @ jaxlie.SO3(start[:4])).log(), (R_g.inverse() @ jaxlie.SO3(goal[:4])).log()])
    return q, fix, base


def uses_arm(spec: VariantSpec, cfg: ATGConfig) -> bool:
    """Whether a variant's curves run the arm's joints: the "arm" rule along the whole path, and
    anchors that take the arm's orientation (`cfg.anchor_orientation == "arm"`)."""
    return spec.orientation == "arm" or cfg.anchor_orientation == "arm"


def make_curve(plan_positions, plan_omega, start, goal, key, cfg: ATGConfig, spec: VariantSpec, ctx: PlanContext) -> TrajCurve:
    """Builds one trajectory's curve: arc lengths, anchors and their orientations, the arm's joints.

    Anchors (`spec.orientation == "anchors"`) sit uniformly in arc length; their orientation is
    the arm's there (`cfg.anchor_orientation == "arm"`, the default; the start-goal geodesic at
    their arc-length fraction with "geodesic"), re-focused on `ctx.target` and perturbed
    by up to `cfg.vrf_perturb_deg` where `spec.refocus`. The "arm" rule computes the arm's joints
    along the path instead (no anchors are used; `key_rot` then holds the arm's orientations at
    the anchors' arc lengths, for the record).

    Args:
      plan_positions: `(k, 3)` a planned path.
      plan_omega: `(k, 3)` the planner's rotation residuals; no variant uses them (kept for the
        planner's API).
      start, goal: `(7,)` endpoint poses.
      key: PRNG key (anchor perturbations, per-point perturbations).
    """
    del plan_omega
    k = plan_positions.shape[0]
    seg = jnp.linalg.norm(plan_positions[1:] - plan_positions[:-1], axis=-1)
    cum = jnp.concatenate([jnp.zeros((1,), seg.dtype), jnp.cumsum(seg)])
    A = cfg.num_anchors
    u_key = jnp.linspace(0.0, 1.0, A + 2)
    key_s = u_key * cum[-1]
    k_anchor, k_point = jax.random.split(key)
    arm = uses_arm(spec, cfg)
    if arm:
        joints, fix, base = _arm(plan_positions, cum, start, goal, cfg, ctx)
    else:
        joints, fix, base = jnp.zeros((k, 7), cum.dtype), jnp.zeros((2, 3), cum.dtype), jnp.zeros((7,), cum.dtype)
    curve = TrajCurve(plan_positions, cum, start, goal, key_s, jnp.zeros((A + 2, 4)), k_point, joints, fix, base)
    s_in = key_s[1:-1]
    pos = jax.vmap(lambda s: _position(curve, s))(s_in)
    if arm:
        R = jaxlie.SO3(jax.vmap(lambda s: _arm_rotation(curve, s).wxyz)(s_in))
    else:
        R = geodesic_rotation(start, goal, u_key[1:-1, None])
    T = jaxlie.SE3.from_rotation_and_translation(R, pos)
    if spec.orientation == "anchors" and spec.refocus:  # the "arm" rule re-focuses per point instead
        T = refocus(T, ctx.target, jaxlie.SE3(ctx.T_eef_cam))
        T = perturb_rotation(k_anchor, T, cfg.vrf_perturb_deg)
    key_rot = jnp.concatenate([start[None, :4], T.rotation().wxyz, goal[None, :4]], axis=0)
    return curve.replace(key_rot=key_rot)


def _position(curve: TrajCurve, s) -> jax.Array:
    return _lerp_rows(curve.positions, _tau(curve, s))


def eval_curve(curve: TrajCurve, s, index, ctx: PlanContext, cfg: ATGConfig, spec: VariantSpec) -> jax.Array:
    """The pose `(7,)` at arc length `s`; `index` (int) seeds the per-point perturbation."""
    p = _position(curve, s)
    if spec.orientation == "anchors":
        # SLERP between consecutive keys (start, anchors, goal) at their arc lengths.
        a = jnp.clip(jnp.searchsorted(curve.key_s, s, side="right") - 1, 0, cfg.num_anchors)
        span = jnp.maximum(curve.key_s[a + 1] - curve.key_s[a], 1e-9)
        f = jnp.clip((s - curve.key_s[a]) / span, 0.0, 1.0)
        R0, R1 = jaxlie.SO3(curve.key_rot[a]), jaxlie.SO3(curve.key_rot[a + 1])
        R = R0 @ jaxlie.SO3.exp(f * (R0.inverse() @ R1).log())
    else:
        R = _arm_rotation(curve, s)
        if spec.refocus:  # mp_vrf: re-focus and perturb every point, no SLERP
            T = refocus(jaxlie.SE3.from_rotation_and_translation(R, p), ctx.target, jaxlie.SE3(ctx.T_eef_cam))
            T = perturb_rotation(jax.random.fold_in(curve.point_key, index), T, cfg.vrf_perturb_deg)
            R = T.rotation()
    pose = jnp.concatenate([R.wxyz, p])
    # Endpoints exactly: the sampled start and the bottleneck (paper Fig. 4a).
    pose = jnp.where(s <= 0.0, curve.start, pose)
    return jnp.where(s >= curve.length, curve.goal, pose)


@jax.jit
def arm_waypoint_rotations(curves: TrajCurve) -> jax.Array:
    """`(n, k, 4)` the arm's orientations at the waypoints of batched "arm" curves."""
    return jax.vmap(lambda c: jax.vmap(lambda s: _arm_rotation(c, s).wxyz)(c.cum))(curves)


@jax.jit
def arm_residuals(curves: TrajCurve) -> tuple[jax.Array, jax.Array]:
    """How far the arm missed: `(n,)` largest waypoint position error (m) and `(n,)` largest
    endpoint orientation fix (rad), of batched "arm" curves."""

    def one(c):
        p = jax.vmap(lambda q: panda_fk(q, c.base).translation())(c.joints)
        return jnp.max(jnp.linalg.norm(p - c.positions, axis=-1)), jnp.max(jnp.linalg.norm(c.arm_fix, axis=-1))

    return jax.vmap(one)(curves)


@functools.partial(jax.jit, static_argnames=("num_points",))
def allocate_points(lengths: jax.Array, keep: jax.Array, num_points: int) -> jax.Array:
    """Points per trajectory: at least 2 per kept one, the rest proportional to length.

    Largest-remainder rounding makes the counts sum to `num_points` exactly.

    Args:
      lengths: `(n,)` path lengths.
      keep: `(n,)` bool.
      num_points: K.

    Returns:
      `(n,)` int32 counts, 0 for dropped trajectories.
    """
    count = jnp.sum(keep)
    rest = num_points - 2 * count
    w = jnp.where(keep, lengths, 0.0)
    raw = w / jnp.maximum(jnp.sum(w), 1e-12) * rest
    fl = jnp.floor(raw)
    rem = jnp.where(keep, raw - fl, -1.0)
    deficit = rest - jnp.sum(fl)
    rank = jnp.argsort(jnp.argsort(-rem))
    extra = (rank < deficit) & keep
    return jnp.where(keep, 2 + fl.astype(jnp.int32) + extra.astype(jnp.int32), 0)


@functools.partial(jax.jit, static_argnames=("cfg", "spec", "num"))
def resample(curves: TrajCurve, counts: jax.Array, ctx: PlanContext, cfg: ATGConfig, spec: VariantSpec, num: int):
    """Flat `(num, 7)` poses: `counts[j]` points uniform in arc length on curve `j`, in order."""
    ends = jnp.cumsum(counts)
    q = jnp.arange(num)
    j = jnp.clip(jnp.searchsorted(ends, q, side="right"), 0, counts.shape[0] - 1)
    m = q - (ends[j] - counts[j])
    u = m / jnp.maximum(counts[j] - 1, 1)

    def one(jj, uu, qq):
        c = jax.tree.map(lambda a: a[jj], curves)
        return eval_curve(c, uu * c.length, qq, ctx, cfg, spec)

    return jax.vmap(one)(j, u, q), ends


@functools.partial(jax.jit, static_argnames=("cfg", "spec"))
def batch_curves(plan: PlanResult, starts, goal, keys, ctx: PlanContext, cfg: ATGConfig, spec: VariantSpec) -> TrajCurve:
    """`make_curve` per trajectory; `goal` `(7,)` shared or `(n, 7)`, one each."""
    return jax.vmap(lambda x, om, s, g, k: make_curve(x, om, s, g, k, cfg, spec, ctx))(
        plan.positions, plan.omega, starts, jnp.broadcast_to(goal, starts.shape), keys
    )


@functools.partial(jax.jit, static_argnames=("cfg", "spec"))
def check_poses(curves: TrajCurve, ctx: PlanContext, cfg: ATGConfig, spec: VariantSpec):
    """`(n, M, 7)` poses at `cfg.check_points` uniform arc lengths per curve."""
    u = jnp.linspace(0.0, 1.0, cfg.check_points)

    def one(c, jj):
        return jax.vmap(lambda uu, i: eval_curve(c, uu * c.length, i, ctx, cfg, spec))(
            u, jnp.arange(cfg.check_points) + jj * cfg.check_points
        )

    return jax.vmap(one)(curves, jnp.arange(curves.cum.shape[0]))




@jax.jit
def anchor_positions(curves: TrajCurve):
    return jax.vmap(lambda c: jax.vmap(lambda s: _position(c, s))(c.key_s[1:-1]))(curves)
