"""Benchmark of anchored trajectory generation (planner + anchors + VRF + SLERP + exact check).

Runs the `op` variant on a synthetic box task with all-round starts; warm-up (compilation)
excluded, median of `repeats`. Also times ATG + rendering the K 64x64 wrist views with the GT
renderer. Targets: <= 1 s for 20k points on one H100 (paper: ~300 s), rendering <= 0.5 s
(paper: ~28 s).

    python -m opgen_jax.bench.atg_bench --num-points 20000
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import time

import jax
import jax.numpy as jnp
import numpy as np
import trimesh

from opgen_jax.atg import ATGConfig, generate_trajectories
from opgen_jax.collision import WarpMesh, bake_sdf
from opgen_jax.geometry import look_at
from opgen_jax.world.task import Skill, Task, Workspace


def _box_task() -> Task:
    centre = np.array([0.0, 0.0, 0.06])
    mesh = trimesh.creation.box(extents=(0.08, 0.08, 0.12))
    mesh.apply_translation(centre)
    goal = np.asarray(look_at(jnp.asarray([0.0, -0.17, 0.08]), jnp.asarray(centre)).wxyz_xyz, np.float64)
    return Task(
        name="bench_box", kind="grasp", mesh=mesh, object_center=centre, bottleneck=goal,
        skill=Skill(goal[None], np.zeros(1)), workspace=Workspace(), bottleneck_threshold=0.18,
    )


def bench_atg(num_points: int = 20000, repeats: int = 3, device: str | None = None, render_batch: int = 4096,
              **overrides) -> dict:
    """Times `generate_trajectories` for `num_points` points.

    Args:
      num_points: K.
      repeats: timed runs after one warm-up.
      device: warp device ("cpu" / "cuda:0"), default the best available; JAX uses its default.
      render_batch: cameras per GT render call for "ATG + rendering".
      overrides: ATGConfig fields (e.g. num_iters=100).

    Returns:
      {"median_s", "times_s", "atg_plus_render_median_s", "render_median_s", "warmup_s",
       "sdf_bake_s", "device", "warp_device", "config", "stats"}.
    """
    task = _box_task()
    t0 = time.perf_counter()
    handle = WarpMesh(task.mesh, device=device)
    sdf = jax.block_until_ready(bake_sdf(handle, voxel_size=0.005, padding=0.05))
    bake_s = time.perf_counter() - t0
    cfg = ATGConfig(num_points=num_points, num_trajectories=max(8, num_points // 100), **overrides)
    t0 = time.perf_counter()
    generate_trajectories(jax.random.key(0), task, sdf, handle, cfg)
    warm = time.perf_counter() - t0
    # ATG + rendering (issue 4): the K wrist views of the trajectories through T_eef_cam, rendered
    # by the GT renderer, segmented, into host memory in batches of `render_batch`: the dataset
    # stage's path (`render_in_batches` with the `augment.renderer=gt` render_fn).
    from opgen_jax.augment.stage import camera_poses, render_in_batches
    from opgen_jax.geometry import Intrinsics
    from opgen_jax.pipeline import gt_segmented_renderer
    from opgen_jax.world.task import default_T_eef_cam

    render_fn = gt_segmented_renderer(task.mesh, handle.device)
    intr = Intrinsics.from_fov(70.0, 64, 64)

    def render_all(poses):
        cams = camera_poses(poses, default_T_eef_cam())
        return render_in_batches(render_fn, cams, intr, render_batch, progress=False)

    render_all(np.asarray(generate_trajectories(jax.random.key(0), task, sdf, handle, cfg)[0].poses))  # warm-up
    times, both, stats = [], [], None
    for r in range(repeats):
        t0 = time.perf_counter()
        traj, stats = generate_trajectories(jax.random.key(r + 1), task, sdf, handle, cfg)
        jax.block_until_ready(traj.poses)  # numpy already; kept for the convention
        times.append(time.perf_counter() - t0)
        render_all(traj.poses)
        both.append(time.perf_counter() - t0)
    return {
        "median_s": statistics.median(times),
        "times_s": times,
        "atg_plus_render_median_s": statistics.median(both),
        "render_median_s": statistics.median(b - a for a, b in zip(times, both, strict=True)),
        "warmup_s": warm,
        "sdf_bake_s": bake_s,
        "device": jax.devices()[0].device_kind,
        "warp_device": handle.device,
        "config": dataclasses.asdict(cfg),
        "stats": stats,
    }


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--num-points", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--device", default=None)
    ap.add_argument("--num-iters", type=int, default=None)
    args = ap.parse_args()
    extra = {} if args.num_iters is None else {"num_iters": args.num_iters}
    res = bench_atg(args.num_points, args.repeats, args.device, **extra)
    res.pop("config")
    print(json.dumps(res, indent=1))
