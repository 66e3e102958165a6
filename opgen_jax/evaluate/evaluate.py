"""Evaluation entry point: Narrow and Omni start sets, batched rollouts, physics check, statistics."""

from __future__ import annotations

import time

import jax
import numpy as np

from opgen_jax.errors import ConfigError
from opgen_jax.evaluate.config import SIMULATORS, START_SETS, EvalConfig, physics_backend
from opgen_jax.evaluate.metrics import summarize
from opgen_jax.evaluate.physics import PhysicsScene, check_skill
from opgen_jax.evaluate.rollout import CollisionChecker, PolicyFn, RolloutResult, rollout
from opgen_jax.evaluate.simulator import Simulator
from opgen_jax.evaluate.starts import eval_starts
from opgen_jax.geometry import Intrinsics
from opgen_jax.world.task import Task, default_T_eef_cam

__all__ = ["evaluate_policy", "run_start_set"]


def run_start_set(
    policy_fn: PolicyFn,
    task: Task,
    cfg: EvalConfig,
    which: str,
    key: jax.Array,
    *,
    simulator: Simulator,
    collision: CollisionChecker | None = None,
    starts: np.ndarray | None = None,
) -> RolloutResult:
    """Rollouts from one start set (`which` = "narrow" or "omni"), as arrays (for videos, scatter plots).

    Args:
      policy_fn: `policy_fn(images, key) -> (N, A, 7)`.
      task: the task (bottleneck, workspace, mesh).
      cfg: evaluation settings.
      which: start set.
      key: PRNG key of the policy's sampling.
      simulator: the visual simulator.
      collision: the collision checker (None: built from the task's true mesh).
      starts: `(N, 7)` overriding the set's start poses.

    Returns:
      `RolloutResult`, with `timings["starts_s"]` added.
    """
    t0 = time.perf_counter()
    if starts is None:
        starts = eval_starts(task, cfg.n_starts, which, cfg.seed, T_eef_cam=simulator.T_eef_cam,
                             half_width_deg=cfg.narrow_half_width_deg, perturb_deg=cfg.start_perturb_deg)
    t_starts = time.perf_counter() - t0
    if collision is None:
        collision = CollisionChecker(task.mesh, margin=cfg.collision_margin, device=cfg.device)
    res = rollout(policy_fn, simulator, starts, key, bottleneck=task.bottleneck, max_steps=cfg.max_steps,
                  success_radius=cfg.success_radius, close_threshold=cfg.close_threshold, collision=collision,
                  out_of_view_min_pixels=cfg.out_of_view_min_pixels, record_trajectory=cfg.record_trajectory,
                  progress=f"eval {which}")
    res.timings["starts_s"] = t_starts
    return res


def evaluate_policy(
    policy_fn: PolicyFn,
    task: Task,
    cfg: EvalConfig,
    key: jax.Array,
    *,
    simulator: Simulator | None = None,
    T_eef_cam: np.ndarray | None = None,
    intrinsics: Intrinsics | None = None,
    rollouts: dict | None = None,
) -> dict:
    """Evaluates a policy from the Narrow and Omni start sets (paper §IV, Table I).

    Args:
      policy_fn: `policy_fn(images (N, H, W, 3) uint8, key) -> (N, A, 7)`, e.g. `Policy.act`.
      task: the task.
      cfg: evaluation settings (`cfg.seed` fixes the starts, shared by all methods).
      key: PRNG key of the policy's sampling.
      simulator: the visual simulator; None builds the GT renderer (`cfg.simulator="gt"`). For
        `cfg.simulator="nerf"` pass `Simulator.from_render_fn(field_render_fn, ...)`.
      T_eef_cam: `(7,)` calibration for the default simulator (default `default_T_eef_cam()`).
      intrinsics: wrist intrinsics for the default simulator (default 64x64, 70° FOV).
      rollouts: a dict that receives each start set's `RolloutResult` by name (with the poses
        of every step where `cfg.record_trajectory`), for the run's videos and figures.

    Returns:
      JSON-ready dict: `{simulator, narrow: {...}, omni: {...}, timings: {...}}`; each set has
      n, successes, sr, wci [lo, hi], dist_mean, dist_median, collisions, collision_rate, closed,
      steps_mean, out_of_view_frac, physical_successes, physical_sr, physical_wci (None where the
      physics check is off), and per_rollout lists (success, distance, steps, collision, closed,
      physical).
    """
    if cfg.simulator not in SIMULATORS:
        raise ConfigError(f"eval.simulator={cfg.simulator!r} is unknown; use one of {SIMULATORS}")
    check = check_skill  # "mujoco": the threaded `mujoco.rollout` replay, `cfg.physics.threads` threads
    if cfg.physics.enabled and physics_backend(cfg.physics) == "mjx":
        from opgen_jax.evaluate.physics.mjx import check_skill_mjx as check
    t_all = time.perf_counter()
    timings: dict = {}
    if simulator is None:
        if cfg.simulator != "gt":
            raise ConfigError(
                "eval.simulator=nerf needs a fitted field: build Simulator.from_render_fn(render_fn, ...) "
                "from the full-scan field and pass it as simulator="
            )
        t0 = time.perf_counter()
        simulator = Simulator.ground_truth(
            task.mesh,
            default_T_eef_cam() if T_eef_cam is None else T_eef_cam,
            intrinsics or Intrinsics.from_fov(70.0, 64, 64),
            device=cfg.device,
        )
        timings["simulator_build_s"] = time.perf_counter() - t0
    collision = CollisionChecker(task.mesh, margin=cfg.collision_margin, device=cfg.device)
    scene = PhysicsScene(task, cfg.physics, cfg.fps) if cfg.physics.enabled else None
    out: dict = {"simulator": simulator.name}
    for which in START_SETS:
        key, k_set = jax.random.split(key)
        t0 = time.perf_counter()
        res = run_start_set(policy_fn, task, cfg, which, k_set, simulator=simulator, collision=collision)
        if rollouts is not None:
            rollouts[which] = res
        t_roll = time.perf_counter() - t0
        physical = None
        t_phys = 0.0
        if scene is not None:
            physical = np.zeros(len(res.success), bool)
            idx = np.nonzero(res.closed)[0]  # only a close command starts the skill
            if len(idx):
                ok, _, t_phys = check(task, res.final_poses[idx], cfg.physics, fps=cfg.fps, scene=scene)
                physical[idx] = ok
        summary = summarize(res, physical)
        summary["per_rollout"] = {
            "success": res.success.tolist(),
            "distance": [float(d) for d in res.distance],
            "steps": res.steps.tolist(),
            "collision": res.collision.tolist(),
            "closed": res.closed.tolist(),  # commanded the skill (else stopped by the step limit)
            "physical": None if physical is None else physical.tolist(),
            # where each rollout stopped, in the bottleneck's frame, and how near it ever came
            "angle_deg": [float(a) for a in res.angle_deg],
            "lateral": [float(v) for v in res.lateral],
            "axial": [float(v) for v in res.axial],
            # signed: the sideways offset (bottleneck x, y; m) and the turn (rotation vector, degrees)
            "offset_xy": [[float(v) for v in o] for o in res.offset_xy],
            "turn_deg": [[float(v) for v in o] for o in res.turn_deg],
            "nearest": [float(v) for v in res.nearest],
            "nearest_angle_deg": [float(v) for v in res.nearest_angle_deg],
        }
        if res.angle_at is not None:  # {"8cm": [...]}: the rotation error on first coming that near, null if never
            summary["per_rollout"]["angle_at"] = {
                f"{100 * r:g}cm": [None if not np.isfinite(v) else float(v) for v in a] for r, a in res.angle_at.items()}
        out[which] = summary
        timings[which] = {
            "starts_s": res.timings["starts_s"],
            "rollout_s": t_roll - res.timings["starts_s"],
            "render_s": res.timings["render_s"],
            "policy_s": res.timings["policy_s"],
            "collision_s": res.timings["collision_s"],
            "physics_s": t_phys,
            "cycles": res.timings["cycles"],
        }
    timings["total_s"] = time.perf_counter() - t_all
    out["timings"] = timings
    return out
