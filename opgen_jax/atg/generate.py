"""Anchored trajectory generation for one task and variant: plan, check, resample to K (§III-C).

Output layout: one flat `(K, 7)` wxyz_xyz array of EEF poses with `episode_ends` (exclusive ends,
as diffusion_policy's ReplayBuffer `meta/episode_ends`), each trajectory one episode in time order,
starting exactly at its sampled start and ending exactly at the bottleneck. The skill segment is
not appended (the augment stage does that).
"""

from __future__ import annotations

import dataclasses

import flax.struct
import jax
import jax.numpy as jnp
import jaxlie
import numpy as np

from opgen_jax.atg.config import ANCHOR_ORIENTATIONS, ARM_BASES, ATGConfig
from opgen_jax.atg.curves import (
    allocate_points,
    anchor_positions,
    arm_residuals,
    arm_waypoint_rotations,
    batch_curves,
    check_poses,
    resample,
    uses_arm,
)
from opgen_jax.atg.planner import PlanContext, linear_paths, plan_batch, refine_batch
from opgen_jax.atg.starts import sample_starts
from opgen_jax.atg.stats import object_points, step_angles, trajectory_stats
from opgen_jax.atg.variants import variant_spec
from opgen_jax.collision import EEFSpheres, SDFGrid, WarpMesh, eef_spheres, sphere_clearance
from opgen_jax.errors import ConfigError
from opgen_jax.geometry import Intrinsics, slerp

__all__ = ["Trajectories", "generate_trajectories"]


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


def _rotation_steps_deg(poses: np.ndarray, ends: np.ndarray) -> np.ndarray:
    ang = np.rad2deg(np.asarray(step_angles(jnp.asarray(poses[:, :4]))))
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
    intrinsics: Intrinsics | None = None,
    start_center=None,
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
      intrinsics: the wrist camera's intrinsics for the in-view statistics, default a 70 degree,
        64 x 64 pinhole (the built-in demonstrations').
      start_center: `(3,)` centre of the start shell, which the starts also face; default
        `task.object_center`, the re-focus target (a diagnostic moves one without the other).

    Returns:
      The trajectories and stats: num_trajectories, num_points, collision_fraction (points with a
      sphere penetrating `mesh_handle`'s mesh, exact), margin_violation_fraction,
      table_violation_fraction, min_clearance, dropped, planner_infeasible, reseeded,
      mean_path_length, max_step_rotation_deg, max_step_length, the view and turning statistics
      of `atg.stats.trajectory_stats` (against `task.mesh`, the mesh the method planned with) and,
      wherever the arm's joints ran (the "arm" orientation rule, and anchors with
      `cfg.anchor_orientation == "arm"`: `atg.curves.uses_arm`), arm_position_error_max_m /
      arm_endpoint_fix_max_deg (how far the Panda missed the planned positions / the start and goal
      orientations; the largest over the kept trajectories).
    """
    from opgen_jax.world.task import default_T_eef_cam

    spec = variant_spec(cfg.variant)
    variant = cfg.variant
    # The variant acts through `spec` and `ctx`; dropping its name from the static config lets
    # variants with equal planners share compiled code.
    cfg = dataclasses.replace(cfg, variant="", centre="estimate")  # the centre is `task.object_center`'s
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
    if cfg.anchor_orientation not in ANCHOR_ORIENTATIONS:
        raise ConfigError(f"atg.anchor_orientation={cfg.anchor_orientation!r} is unknown; "
                          f"valid: {', '.join(ANCHOR_ORIENTATIONS)}")
    if cfg.arm_base not in ARM_BASES:
        raise ConfigError(f"atg.arm_base={cfg.arm_base!r} is unknown; valid: {', '.join(ARM_BASES)}")
    if cfg.arm_base == "auto" and not (cfg.arm_base_distance > 0 and len(cfg.arm_base_azimuths_deg) > 0):
        raise ConfigError(f"atg.arm_base=auto needs atg.arm_base_distance > 0 (got {cfg.arm_base_distance}) and at "
                          f"least one of atg.arm_base_azimuths_deg (got {list(cfg.arm_base_azimuths_deg)})")
    if cfg.approach_m < 0:
        raise ConfigError(f"atg.approach_m={cfg.approach_m} must be >= 0 (metres)")
    # the planner aims at the pre-grasp pose; the straight approach is appended after resampling
    approach_dir = np.asarray(jaxlie.SO3(jnp.asarray(bottleneck[:4])).as_matrix(), np.float64)[:, 2]
    pre_grasp = bottleneck.copy()
    pre_grasp[4:7] -= cfg.approach_m * approach_dir
    if cfg.approach_cone_deg > 0 or cfg.approach_rot_deg > 0:  # one pre-grasp per trajectory
        # a key of its own: with the options off, every other draw is as before
        pre_grasp = approach_pre_grasps(jax.random.fold_in(key, 0xA99), bottleneck, cfg.num_trajectories, cfg)
    goal = jnp.asarray(pre_grasp, jnp.float32)
    ctx = PlanContext(
        spheres=spheres,
        T_eef_cam=T_ec,
        target=target,
        # The planner checks collisions with the orientation model the variant ends up with as far
        # as it is known before planning: re-focused for the re-focusing variants, the start-goal
        # geodesic otherwise (a stand-in for the arm's orientations, which depend on the path: the
        # exact check below drops what the stand-in missed; exact for no_vrf with
        # `anchor_orientation="geodesic"`). No residuals: no variant uses them.
        refocus_rotations=spec.refocus,
        optimise_rotation=False,
    )
    # Variants whose orientations follow the arm and are not re-focused (`mp_only`; `no_vrf`, whose
    # anchors are the arm's) re-plan with the arm's orientations once a path exists. The re-focused
    # ones plan with re-focused orientations already; the arm only changes their roll.
    arm_guided = spec.orientation == "arm" or (not spec.refocus and cfg.anchor_orientation == "arm")
    n = cfg.num_trajectories
    k_start, k_plan, k_curve = jax.random.split(key, 3)
    starts = sample_starts(
        k_start,
        task if start_center is None else task.workspace,
        n,
        object_center=None if start_center is None else np.asarray(start_center, np.float64),
        azimuth_range_deg=cfg.azimuth_range_deg,
        radius=cfg.radius,
        elevation_deg=cfg.elevation_deg,
        perturb_deg=cfg.start_perturb_deg,
        T_eef_cam=T_ec,
    )
    curve_keys = jax.random.split(k_curve, n)

    if not spec.plan:
        plan = linear_paths(starts, goal, cfg)
        curves = batch_curves(plan, starts, goal, curve_keys, ctx, cfg, curve_spec)
        keep = np.ones(n, bool)
        infeasible = reseeded = 0
    else:
        keep = np.zeros(n, bool)
        plan = curves = None
        infeasible = reseeded = 0
        for r in range(1 + cfg.reseed_rounds):
            keys = jax.random.split(jax.random.fold_in(k_plan, r), n)
            new_plan = plan_batch(starts, goal, sdf, keys, ctx, cfg)
            ck = jax.random.split(jax.random.fold_in(k_curve, r), n)
            new_curves = batch_curves(new_plan, starts, goal, ck, ctx, cfg, curve_spec)
            if arm_guided:
                # second pass: clear the mesh with the arm's own orientations along the path
                guide = arm_waypoint_rotations(new_curves)
                new_plan = refine_batch(new_plan.positions, starts, goal, sdf, guide, ctx, cfg)
                new_curves = batch_curves(new_plan, starts, goal, ck, ctx, cfg, curve_spec)
            feas = np.asarray(new_plan.feasible)
            clear, height, active = _exact_clearance(np.asarray(check_poses(new_curves, ctx, cfg, curve_spec)), spheres, mesh_handle, goal_np, cfg)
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
    view = trajectory_stats(poses, ends_np, bottleneck, np.asarray(target), np.asarray(T_ec),
                            intrinsics or Intrinsics.from_fov(70.0, 64, 64), object_points(task.mesh), n_app)
    if uses_arm(curve_spec, cfg):
        pos_err, fix = (np.asarray(a)[kept_idx] for a in arm_residuals(curves))
        view["arm_position_error_max_m"] = float(pos_err.max())
        view["arm_endpoint_fix_max_deg"] = float(np.rad2deg(fix.max()))
    step_len = np.linalg.norm(np.diff(poses[:, 4:7], axis=0), axis=-1)
    same = np.ones(len(step_len), bool)
    same[ends_np[:-1] - 1] = False
    anchor_pos = anchor_positions(curves)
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
        **view,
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


def approach_pre_grasps(key: jax.Array, bottleneck: np.ndarray, n: int, cfg: ATGConfig) -> np.ndarray:
    """`(n, 7)` float64 pre-grasp poses, one per trajectory (`atg.approach_cone_deg`,
    `atg.approach_rot_deg`): each `approach_m` back from the bottleneck along a direction drawn
    uniformly on the cap of the cone of half-angle `approach_cone_deg` about the approach axis
    (EEF +z), its orientation the bottleneck's turned by an angle uniform in `[0,
    approach_rot_deg]` about a uniformly random axis (in the EEF frame)."""
    b = np.asarray(bottleneck, np.float64)
    with jax.enable_x64(True):
        R_b = np.asarray(jaxlie.SO3(jnp.asarray(b[:4])).as_matrix(), np.float64)
    k_dir, k_az, k_axis, k_ang = jax.random.split(key, 4)
    cos_c = np.cos(np.radians(cfg.approach_cone_deg))
    cos_t = 1.0 - np.asarray(jax.random.uniform(k_dir, (n,)), np.float64) * (1.0 - cos_c)
    sin_t = np.sqrt(np.clip(1.0 - cos_t**2, 0.0, None))
    phi = 2 * np.pi * np.asarray(jax.random.uniform(k_az, (n,)), np.float64)
    local = np.stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t], axis=-1)  # about EEF +z
    out = np.repeat(b[None], n, 0)
    out[:, 4:7] = b[4:7] - cfg.approach_m * local @ R_b.T
    if cfg.approach_rot_deg > 0:
        axis = np.asarray(jax.random.normal(k_axis, (n, 3)), np.float64)
        axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
        ang = np.radians(cfg.approach_rot_deg) * np.asarray(jax.random.uniform(k_ang, (n,)), np.float64)
        with jax.enable_x64(True):
            turn = jaxlie.SO3.exp(jnp.asarray(axis * ang[:, None]))
            out[:, :4] = np.asarray((jaxlie.SO3(jnp.asarray(b[:4])) @ turn).wxyz)
    return out


def _append_approach(poses: np.ndarray, counts: np.ndarray, bottleneck: np.ndarray, pre_grasp: np.ndarray,
                     n_app: int) -> tuple[np.ndarray, np.ndarray]:
    """Appends `n_app` poses from the pre-grasp to the bottleneck (ending on it) to every trajectory:
    linear in position, SLERP from the pre-grasp's orientation to the bottleneck's. `pre_grasp`
    `(7,)` is every trajectory's, `(n, 7)` one per trajectory (by index in `counts`)."""
    if n_app == 0:
        return poses, counts
    tau = (np.arange(1, n_app + 1) / n_app)[:, None]
    pre = np.broadcast_to(np.asarray(pre_grasp, np.float64), (len(counts), 7))

    def segment(p):
        seg = np.repeat(bottleneck[None], n_app, 0).astype(np.float32)
        seg[:, 4:7] = (p[4:7] + tau * (bottleneck[4:7] - p[4:7])).astype(np.float32)
        if not np.array_equal(p[:4], bottleneck[:4]):  # the approach turns to the bottleneck's orientation
            with jax.enable_x64(True):
                q = slerp(jaxlie.SE3(jnp.asarray(p)), jaxlie.SE3(jnp.asarray(bottleneck, jnp.float64)),
                          jnp.asarray(tau[:, 0])).wxyz_xyz
            seg[:, :4] = np.asarray(q)[:, :4]
        return seg

    parts, start = [], 0
    for i, c in enumerate(counts):
        if c > 0:
            parts += [poses[start:start + c], segment(pre[i])]
        start += c
    return np.concatenate(parts, 0), np.where(counts > 0, counts + n_app, 0)
