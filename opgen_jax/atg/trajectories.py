"""Anchored trajectory generation: plan, anchor, re-focus, SLERP, resample to K points (§III-D).

Output layout: one flat `(K, 7)` wxyz_xyz array of EEF poses with `episode_ends` (exclusive ends,
as diffusion_policy's ReplayBuffer `meta/episode_ends`), each trajectory one episode in time order,
starting exactly at its sampled start and ending exactly at the bottleneck. The skill segment is
not appended (the augment stage does that).

A trajectory is a continuous curve in arc length `s` in [0, L]: positions interpolate the planned
waypoints linearly; orientations come from one of three rules (the variant's `orientation`):
"anchors" (SLERP between the start, the anchors and the bottleneck, at their arc lengths),
"planner" (the planner's own orientation model) or "every_point" (re-focus + perturbation at
every sample, no SLERP). Resampling places `n_j` points uniformly in arc length on trajectory `j`,
with `n_j` proportional to its length and `sum n_j = K`: one step length for all trajectories.
Everything after planning is fixed-shape and vmapped (no Python loop over trajectories).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import flax.struct
import jax
import jax.numpy as jnp
import jaxlie
import numpy as np

from opgen_jax.atg.config import ATGConfig
from opgen_jax.atg.planner import PlanContext, PlanResult, linear_paths, plan_batch
from opgen_jax.atg.starts import sample_starts
from opgen_jax.atg.vrf import refocus
from opgen_jax.collision import EEFSpheres, SDFGrid, WarpMesh, eef_spheres, sphere_clearance
from opgen_jax.errors import ConfigError
from opgen_jax.geometry import perturb_rotation

__all__ = [
    "VariantSpec",
    "VARIANTS",
    "variant_spec",
    "Trajectories",
    "TrajCurve",
    "make_curve",
    "eval_curve",
    "allocate_points",
    "resample",
    "generate_trajectories",
]


class VariantSpec(NamedTuple):
    """One row of the variants table (docs/architecture.md §3), as data.

    Attributes:
      plan: collision-free planner (else straight lines).
      orientation: "anchors", "planner" or "every_point".
      refocus: re-focus the anchors (or every point) on the object.
    """

    plan: bool
    orientation: str
    refocus: bool


VARIANTS: dict[str, VariantSpec] = {
    "op": VariantSpec(plan=True, orientation="anchors", refocus=True),
    "no_vrf": VariantSpec(plan=True, orientation="anchors", refocus=False),
    "mp_only": VariantSpec(plan=True, orientation="planner", refocus=False),
    "mp_vrf": VariantSpec(plan=True, orientation="every_point", refocus=True),
    "linear": VariantSpec(plan=False, orientation="anchors", refocus=True),
}


def variant_spec(name: str) -> VariantSpec:
    """The spec of an ATG variant; an unknown name raises `ConfigError` listing the valid ones."""
    if name not in VARIANTS:
        raise ConfigError(f"atg.variant={name!r} is unknown; valid variants: {', '.join(VARIANTS)}")
    return VARIANTS[name]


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


@flax.struct.dataclass
class Trajectories:
    """The ATG output: kept trajectories, flat.

    Attributes:
      poses: `(K, 7)` wxyz_xyz EEF poses, trajectories one after another.
      episode_ends: `(n,)` int64 exclusive end index of each trajectory in `poses`.
      starts: `(n, 7)` the sampled start poses (== first pose of each episode).
      anchors: `(n, A, 7)` anchor poses S_ap after re-focus (planner poses where no re-focus).
      lengths: `(n,)` path lengths, m.
    """

    poses: np.ndarray
    episode_ends: np.ndarray
    starts: np.ndarray
    anchors: np.ndarray
    lengths: np.ndarray

    @property
    def num_trajectories(self) -> int:
        return int(self.episode_ends.shape[0])

    def episode(self, j: int) -> np.ndarray:
        """`(n_j, 7)` poses of trajectory `j`."""
        lo = 0 if j == 0 else int(self.episode_ends[j - 1])
        return self.poses[lo : int(self.episode_ends[j])]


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
def _curves(plan: PlanResult, starts, goal, keys, ctx: PlanContext, cfg: ATGConfig, spec: VariantSpec) -> TrajCurve:
    return jax.vmap(lambda x, om, s, k: make_curve(x, om, s, goal, k, cfg, spec, ctx))(
        plan.positions, plan.omega, starts, keys
    )


@functools.partial(jax.jit, static_argnames=("cfg", "spec"))
def _check_poses(curves: TrajCurve, ctx: PlanContext, cfg: ATGConfig, spec: VariantSpec):
    """`(n, M, 7)` poses at `cfg.check_points` uniform arc lengths per curve."""
    u = jnp.linspace(0.0, 1.0, cfg.check_points)

    def one(c, jj):
        return jax.vmap(lambda uu, i: eval_curve(c, uu * c.length, i, ctx, cfg, spec))(
            u, jnp.arange(cfg.check_points) + jj * cfg.check_points
        )

    return jax.vmap(one)(curves, jnp.arange(curves.cum.shape[0]))


def _select(mask: np.ndarray, a, b):
    """Per-trajectory `where(mask, a, b)` over two batched pytrees."""
    m = jnp.asarray(mask)
    return jax.tree.map(lambda x, y: jnp.where(m.reshape(-1, *[1] * (x.ndim - 1)), x, y), a, b)


@jax.jit
def _world_centres(poses, spheres: EEFSpheres):
    return jaxlie.SE3(poses[..., None, :]) @ spheres.centres


def _exact_clearance(poses: np.ndarray, spheres: EEFSpheres, mesh: WarpMesh, goal_p: np.ndarray, cfg: ATGConfig):
    """Exact warp clearance `(*, S)`, table heights `(*, S)` and the goal-zone mask `(*,)`."""
    centres = np.asarray(_world_centres(jnp.asarray(poses), spheres))
    radii = np.asarray(spheres.radii)
    clear = sphere_clearance(centres, radii, mesh, impl="warp")
    height = centres[..., 2] - radii
    active = np.linalg.norm(np.asarray(poses)[..., 4:7] - goal_p, axis=-1) > cfg.goal_exempt_radius
    return clear, height, active


def _passes(clear, height, active, cfg: ATGConfig) -> np.ndarray:
    ok = (clear >= cfg.collision_margin) & (height >= cfg.table_height + cfg.table_margin)
    return np.all(ok | ~active[..., None], axis=(-2, -1))


@jax.jit
def _step_angles(wxyz):
    R0, R1 = jaxlie.SO3(wxyz[:-1]), jaxlie.SO3(wxyz[1:])
    return jnp.linalg.norm((R0.inverse() @ R1).log(), axis=-1)


@jax.jit
def _anchor_positions(curves: TrajCurve):
    return jax.vmap(lambda c: jax.vmap(lambda s: _position(c, s))(c.key_s[1:-1]))(curves)


def _rotation_steps_deg(poses: np.ndarray, ends: np.ndarray) -> np.ndarray:
    ang = np.rad2deg(np.asarray(_step_angles(jnp.asarray(poses[:, :4]))))
    same = np.ones(len(ang), bool)
    same[ends[:-1] - 1] = False  # the step from one episode's end to the next one's start
    return ang[same]


def generate_trajectories(
    key: jax.Array,
    task,
    sdf: SDFGrid,
    mesh_handle: WarpMesh,
    cfg: ATGConfig,
    T_eef_cam=None,
    *,
    spheres: EEFSpheres | None = None,
) -> tuple[Trajectories, dict]:
    """Anchored trajectory generation for one task and variant.

    Args:
      key: PRNG key.
      task: a `Task` (object centre, bottleneck, workspace).
      sdf: the planner's SDF grid of the (extracted) object mesh.
      mesh_handle: exact warp mesh for the final collision check and the statistics (pass the
        true object for `collision_fraction` against it).
      cfg: the ATG config.
      T_eef_cam: `(7,)` camera calibration, default `default_T_eef_cam()`.
      spheres: EEF collision model, default `eef_spheres()`.

    Returns:
      The trajectories and stats: num_trajectories, num_points, collision_fraction (points with a
      sphere penetrating the mesh, exact), margin_violation_fraction, table_violation_fraction,
      min_clearance, dropped, planner_infeasible, reseeded, mean_path_length,
      max_step_rotation_deg, max_step_length.
    """
    from opgen_jax.world.task import default_T_eef_cam

    spec = variant_spec(cfg.variant)
    variant = cfg.variant
    # The variant acts through `spec` and `ctx`; dropping its name from the static config lets
    # variants with equal planners share compiled code.
    cfg = dataclasses.replace(cfg, variant="")
    if cfg.num_points < 2 * cfg.num_trajectories:
        raise ConfigError(
            f"atg.num_points ({cfg.num_points}) must be at least 2 * atg.num_trajectories "
            f"({cfg.num_trajectories}); raise num_points or lower num_trajectories"
        )
    if cfg.num_waypoints < 3 or cfg.num_seeds < 1 or cfg.num_anchors < 0:
        raise ConfigError("atg: need num_waypoints >= 3, num_seeds >= 1, num_anchors >= 0")
    spheres = spheres or eef_spheres()
    # Curves only depend on the orientation rule: `linear` then shares compiled code with `op`.
    curve_spec = spec._replace(plan=True)
    T_ec = jnp.asarray(default_T_eef_cam() if T_eef_cam is None else T_eef_cam, jnp.float32)
    target = jnp.asarray(task.object_center, jnp.float32)
    bottleneck = np.asarray(task.bottleneck, np.float64)
    goal_np = bottleneck[4:7].astype(np.float32)
    if cfg.approach_m < 0:
        raise ConfigError(f"atg.approach_m={cfg.approach_m} must be >= 0 (metres)")
    # the planner aims at the pre-grasp pose; the straight approach is appended after resampling
    approach_dir = np.asarray(jaxlie.SO3(jnp.asarray(bottleneck[:4])).as_matrix(), np.float64)[:, 2]
    pre_grasp = bottleneck.copy()
    pre_grasp[4:7] -= cfg.approach_m * approach_dir
    goal = jnp.asarray(pre_grasp, jnp.float32)
    ctx = PlanContext(
        spheres=spheres,
        T_eef_cam=T_ec,
        target=target,
        refocus_rotations=spec.refocus,
        optimise_rotation=not spec.refocus,
    )
    n = cfg.num_trajectories
    k_start, k_plan, k_curve = jax.random.split(key, 3)
    starts = sample_starts(
        k_start,
        task,
        n,
        azimuth_range_deg=cfg.azimuth_range_deg,
        radius=cfg.radius,
        elevation_deg=cfg.elevation_deg,
        perturb_deg=cfg.start_perturb_deg,
        T_eef_cam=T_ec,
    )
    curve_keys = jax.random.split(k_curve, n)

    if not spec.plan:
        plan = linear_paths(starts, goal, cfg)
        curves = _curves(plan, starts, goal, curve_keys, ctx, cfg, curve_spec)
        keep = np.ones(n, bool)
        infeasible = reseeded = 0
    else:
        keep = np.zeros(n, bool)
        plan = curves = None
        infeasible = reseeded = 0
        for r in range(1 + cfg.reseed_rounds):
            keys = jax.random.split(jax.random.fold_in(k_plan, r), n)
            new_plan = plan_batch(starts, goal, sdf, keys, ctx, cfg)
            new_curves = _curves(new_plan, starts, goal, jax.random.split(jax.random.fold_in(k_curve, r), n), ctx, cfg, curve_spec)
            feas = np.asarray(new_plan.feasible)
            clear, height, active = _exact_clearance(np.asarray(_check_poses(new_curves, ctx, cfg, curve_spec)), spheres, mesh_handle, goal_np, cfg)
            ok = feas & _passes(clear, height, active, cfg)
            if r == 0:
                infeasible = int(np.sum(~feas))
                plan, curves, keep = new_plan, new_curves, ok
            else:
                take = ~keep & ok
                reseeded += int(np.sum(take))
                plan = _select(take, new_plan, plan)
                curves = _select(take, new_curves, curves)
                keep = keep | ok
            if keep.all():
                break

    lengths = curves.cum[:, -1]
    for _ in range(3):
        if not keep.any():
            break
        n_app = _approach_points(np.asarray(lengths)[keep], cfg)
        n_planned = cfg.num_points - n_app * int(keep.sum())
        counts = allocate_points(lengths, jnp.asarray(keep), n_planned)
        poses, ends = resample(curves, counts, ctx, cfg, curve_spec, n_planned)
        poses, counts = _append_approach(np.asarray(poses), np.asarray(counts), bottleneck, pre_grasp, n_app)
        clear, height, active = _exact_clearance(poses, spheres, mesh_handle, goal_np, cfg)
        if not spec.plan:
            break
        # The exact check of the final samples is the guarantee; drop any trajectory that fails it
        # between the check points and hand its points to the others.
        counts_np = np.asarray(counts)
        traj_of = np.repeat(np.arange(n), counts_np)
        ok_pt = _passes(clear[:, None], height[:, None], active[:, None], cfg)
        bad = np.unique(traj_of[~ok_pt])
        if bad.size == 0:
            break
        keep[bad] = False
    if not keep.any():
        raise ConfigError(
            f"atg: no collision-free trajectory found for any of {n} starts (variant {variant}); "
            "check the bottleneck is clear of the mesh, or raise atg.num_seeds / atg.num_iters"
        )

    counts_np = np.asarray(counts)
    kept_idx = np.flatnonzero(keep)
    ends_np = np.cumsum(counts_np[kept_idx]).astype(np.int64)
    rot_steps = _rotation_steps_deg(poses, ends_np)
    step_len = np.linalg.norm(np.diff(poses[:, 4:7], axis=0), axis=-1)
    same = np.ones(len(step_len), bool)
    same[ends_np[:-1] - 1] = False
    anchor_pos = _anchor_positions(curves)
    anchors = np.concatenate(
        [np.asarray(curves.key_rot)[kept_idx, 1:-1], np.asarray(anchor_pos)[kept_idx]], axis=-1
    ).astype(np.float32)
    penetrating = np.any(clear < 0.0, axis=-1)
    stats = {
        "variant": variant,
        "num_trajectories": int(len(kept_idx)),
        "num_points": int(poses.shape[0]),
        "collision_fraction": float(np.mean(penetrating)),
        "margin_violation_fraction": float(np.mean(np.any((clear < cfg.collision_margin) & active[:, None], axis=-1))),
        "table_violation_fraction": float(np.mean(np.any(height < cfg.table_height, axis=-1))),
        "min_clearance": float(np.min(np.where(active[:, None], clear, np.inf))) if active.any() else float("nan"),
        "dropped": int(n - len(kept_idx)),
        "planner_infeasible": int(infeasible),
        "reseeded": int(reseeded),
        "mean_path_length": float(np.mean(np.asarray(lengths)[kept_idx]) + cfg.approach_m),
        "approach_points": int(n_app),
        "max_step_rotation_deg": float(rot_steps.max()) if rot_steps.size else 0.0,
        "max_step_length": float(step_len[same].max()) if same.any() else 0.0,
    }
    traj = Trajectories(
        poses=poses.astype(np.float32),
        episode_ends=ends_np,
        starts=np.asarray(starts)[kept_idx],
        anchors=anchors,
        lengths=np.asarray(lengths)[kept_idx] + cfg.approach_m,
    )
    return traj, stats


def _approach_points(planned_lengths: np.ndarray, cfg: ATGConfig) -> int:
    """Poses on each straight approach, spaced like the rest of the dataset (0 without one)."""
    if cfg.approach_m <= 0:
        return 0
    total = float(np.sum(planned_lengths)) + cfg.approach_m * len(planned_lengths)
    spacing = total / max(cfg.num_points, 1)
    n = max(1, int(round(cfg.approach_m / max(spacing, 1e-9))))
    # leave the planned parts at least 2 points each
    return int(min(n, max(1, (cfg.num_points - 2 * len(planned_lengths)) // (2 * len(planned_lengths)))))


def _append_approach(poses: np.ndarray, counts: np.ndarray, bottleneck: np.ndarray, pre_grasp: np.ndarray,
                     n_app: int) -> tuple[np.ndarray, np.ndarray]:
    """Appends `n_app` poses from the pre-grasp to the bottleneck (ending on it) to every trajectory."""
    if n_app == 0:
        return poses, counts
    tau = (np.arange(1, n_app + 1) / n_app)[:, None]
    seg = np.repeat(bottleneck[None], n_app, 0).astype(np.float32)
    seg[:, 4:7] = (pre_grasp[4:7] + tau * (bottleneck[4:7] - pre_grasp[4:7])).astype(np.float32)
    parts, start = [], 0
    for c in counts:
        if c > 0:
            parts += [poses[start:start + c], seg]
        start += c
    return np.concatenate(parts, 0), np.where(counts > 0, counts + n_app, 0)

