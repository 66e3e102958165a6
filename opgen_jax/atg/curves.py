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
]


@flax.struct.dataclass
class TrajCurve:
    """One trajectory as a curve in arc length (see module docstring).

    Attributes:
      positions: `(k, 3)` waypoints.
      omega: `(k, 3)` planner rotation residuals.
      cum: `(k,)` arc length at each waypoint; `cum[-1]` is the length L.
      start, goal: `(7,)` endpoint poses.
      key_s: `(A + 2,)` arc lengths of start, anchors, goal.
      key_rot: `(A + 2, 4)` wxyz orientations there (anchors already re-focused/perturbed).
      point_key: PRNG key of per-point perturbations ("every_point").
    """

    positions: jax.Array
    omega: jax.Array
    cum: jax.Array
    start: jax.Array
    goal: jax.Array
    key_s: jax.Array
    key_rot: jax.Array
    point_key: jax.Array

    @property
    def length(self) -> jax.Array:
        return self.cum[-1]


def _lerp_rows(a: jax.Array, tau: jax.Array) -> jax.Array:
    """Row interpolation of `(k, d)` at fractional index `tau` (scalar)."""
    k = a.shape[0]
    i0 = jnp.clip(jnp.floor(tau).astype(jnp.int32), 0, k - 2)
    f = tau - i0
    return (1.0 - f) * a[i0] + f * a[i0 + 1]


def _planner_rotation(curve: TrajCurve, s, ctx: PlanContext) -> jaxlie.SO3:
    """The planner's orientation at arc length `s` (same model the planner optimised)."""
    k = curve.positions.shape[0]
    tau = jnp.interp(s, curve.cum, jnp.arange(k, dtype=curve.cum.dtype))
    from opgen_jax.atg.planner import planner_rotations

    pos = _lerp_rows(curve.positions, tau)[None]
    om = _lerp_rows(curve.omega, tau)[None]
    R = planner_rotations(pos, om, curve.start, curve.goal, ctx, t=(tau / (k - 1))[None])
    return jaxlie.SO3(R.wxyz[0])


def make_curve(plan_positions, plan_omega, start, goal, key, cfg: ATGConfig, spec: VariantSpec, ctx: PlanContext) -> TrajCurve:
    """Builds one trajectory's curve: arc lengths, anchors, their (re-focused) orientations.

    Args:
      plan_positions, plan_omega: `(k, 3)` a planned path and its rotation residuals.
      start, goal: `(7,)` endpoint poses.
      key: PRNG key (anchor perturbations, per-point perturbations).
    """
    seg = jnp.linalg.norm(plan_positions[1:] - plan_positions[:-1], axis=-1)
    cum = jnp.concatenate([jnp.zeros((1,), seg.dtype), jnp.cumsum(seg)])
    A = cfg.num_anchors
    key_s = jnp.linspace(0.0, 1.0, A + 2) * cum[-1]
    k_anchor, k_point = jax.random.split(key)
    partial = TrajCurve(plan_positions, plan_omega, cum, start, goal, key_s, jnp.zeros((A + 2, 4)), k_point)
    s_in = key_s[1:-1]
    R = jax.vmap(lambda s: _planner_rotation(partial, s, ctx).wxyz)(s_in)
    pos = jax.vmap(lambda s: _position(partial, s))(s_in)
    T = jaxlie.SE3.from_rotation_and_translation(jaxlie.SO3(R), pos)
    if spec.refocus:
        T = refocus(T, ctx.target, jaxlie.SE3(ctx.T_eef_cam))
        T = perturb_rotation(k_anchor, T, cfg.vrf_perturb_deg)
    key_rot = jnp.concatenate([start[None, :4], T.rotation().wxyz, goal[None, :4]], axis=0)
    return partial.replace(key_rot=key_rot)


def _position(curve: TrajCurve, s) -> jax.Array:
    k = curve.positions.shape[0]
    tau = jnp.interp(s, curve.cum, jnp.arange(k, dtype=curve.cum.dtype))
    return _lerp_rows(curve.positions, tau)


def eval_curve(curve: TrajCurve, s, index, ctx: PlanContext, cfg: ATGConfig, spec: VariantSpec) -> jax.Array:
    """The pose `(7,)` at arc length `s`; `index` (int) seeds the per-point perturbation."""
    p = _position(curve, s)
    if spec.orientation == "anchors":
        a = jnp.clip(jnp.searchsorted(curve.key_s, s, side="right") - 1, 0, cfg.num_anchors)
        span = jnp.maximum(curve.key_s[a + 1] - curve.key_s[a], 1e-9)
        f = jnp.clip((s - curve.key_s[a]) / span, 0.0, 1.0)
        R0, R1 = jaxlie.SO3(curve.key_rot[a]), jaxlie.SO3(curve.key_rot[a + 1])
        R = R0 @ jaxlie.SO3.exp(f * (R0.inverse() @ R1).log())
    else:
        R = _planner_rotation(curve, s, ctx)
        if spec.orientation == "every_point":
            T = refocus(jaxlie.SE3.from_rotation_and_translation(R, p), ctx.target, jaxlie.SE3(ctx.T_eef_cam))
            T = perturb_rotation(jax.random.fold_in(curve.point_key, index), T, cfg.vrf_perturb_deg)
            R = T.rotation()
    pose = jnp.concatenate([R.wxyz, p])
    # Endpoints exactly: the sampled start and the bottleneck (paper Fig. 4a).
    pose = jnp.where(s <= 0.0, curve.start, pose)
    return jnp.where(s >= curve.length, curve.goal, pose)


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
    return jax.vmap(lambda x, om, s, k: make_curve(x, om, s, goal, k, cfg, spec, ctx))(
        plan.positions, plan.omega, starts, keys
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
