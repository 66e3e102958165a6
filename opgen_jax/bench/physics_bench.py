"""Benchmark of the physics check: the serial MuJoCo replay vs the threaded `mujoco.rollout` (vs MJX).

Random stop poses near the task's bottleneck (a few cm and degrees off, so some grasps hold and
some do not) are checked by every requested backend at the default settings (mug: 159 control
steps x 25 MuJoCo steps a pose); reports seconds, poses/s, and how far each backend agrees with the
first one (success flags, largest value gap). Takes ~1 min for n=200 serial + rollout on a 2-core
CPU; `--small` (n=8) a few seconds.

    python -m opgen_jax.bench.physics_bench [--n 200] [--task mug] [--backends serial rollout mjx]
    python -m opgen_jax.bench.physics_bench --n 16 --hold-s 1.0 --backends rollout mjx   # MJX vs MuJoCo (GPU)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np
from scipy.spatial.transform import Rotation

from opgen_jax.evaluate.config import PhysicsConfig
from opgen_jax.evaluate.physics import PhysicsScene, check_skill
from opgen_jax.world.tasks import get_task

BACKENDS = ("serial", "rollout", "mjx")


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def stop_poses(task, n: int, seed: int = 0, shift_m: float = 0.015, tilt_deg: float = 3.0) -> np.ndarray:
    """`(n, 7)` wxyz_xyz: the bottleneck shifted in its own frame by N(0, shift_m) per axis and
    turned about a random axis by N(0, tilt_deg)."""
    rng = np.random.default_rng(seed)
    B = np.asarray(task.bottleneck, np.float64)
    R = Rotation.from_quat(B[:4], scalar_first=True)
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    turn = Rotation.from_rotvec(axis * np.deg2rad(rng.normal(0.0, tilt_deg, (n, 1))))
    out = np.empty((n, 7))
    out[:, :4] = (R * turn).as_quat(scalar_first=True)
    out[:, 4:] = B[4:7] + R.apply(rng.normal(0.0, shift_m, (n, 3)))
    return out


def bench_physics(n: int = 200, task_name: str = "mug", backends=("serial", "rollout"), threads: int | None = None,
                  *, seed: int = 0, cfg: PhysicsConfig | None = None) -> dict:
    """Times the physics check of `n` stop poses per backend (one warm-up pose first, excluded).

    Args:
      n: stop poses.
      task_name: built-in task with physics parts.
      backends: any of "serial" (`PhysicsScene.check` per pose), "rollout" (`check_skill`, threaded
        `mujoco.rollout`), "mjx" (`check_skill_mjx`: timed twice, the first call compiles).
      threads: rollout threads (None: all cores).
      seed: seed of the poses.
      cfg: physics settings (default `PhysicsConfig()`: the paper-scale 5 s hold).

    Returns:
      {"device", "cpu_count", "threads", "task", "n", "mujoco_steps_per_pose", "backends": {name:
      {"s", "poses_per_s", "success_rate", "flags_agree", "max_value_gap" (vs the first backend);
      mjx also "s_with_compile"}}}.
    """
    bad = [b for b in backends if b not in BACKENDS]
    if bad:
        raise ValueError(f"unknown backend(s) {bad}; use {BACKENDS}")
    task = get_task(task_name)
    cfg = cfg or PhysicsConfig()
    scene = PhysicsScene(task, cfg)
    poses = stop_poses(task, n, seed)
    sch = scene.schedule(poses[:1])
    out = {"device": _cpu_name(), "cpu_count": os.cpu_count(),
           "threads": threads or os.cpu_count(), "task": task_name, "n": n,
           "mujoco_steps_per_pose": sch.n_control * sch.substeps, "backends": {}}
    ref = None
    for b in backends:
        row: dict = {}
        if b == "mjx":
            from opgen_jax.evaluate.physics.mjx import check_skill_mjx

            _, _, row["s_with_compile"] = check_skill_mjx(task, poses, cfg, scene=scene)
            ok, vals, dt = check_skill_mjx(task, poses, cfg, scene=scene)
        else:
            impl = "serial" if b == "serial" else "rollout"
            check_skill(task, poses[:1], cfg, scene=scene, threads=threads, impl=impl)  # warm-up
            t0 = time.perf_counter()
            ok, vals, _ = check_skill(task, poses, cfg, scene=scene, threads=threads, impl=impl)
            dt = time.perf_counter() - t0
        row.update(s=dt, poses_per_s=n / dt, success_rate=float(np.mean(ok)))
        if ref is None:
            ref = (ok, vals)
        row["flags_agree"] = float(np.mean(ok == ref[0]))
        row["max_value_gap"] = float(np.max(np.abs(vals - ref[1]))) if n else 0.0
        out["backends"][b] = row
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--task", default="mug")
    ap.add_argument("--backends", nargs="+", default=["serial", "rollout"], choices=BACKENDS)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--small", action="store_true", help="n=8")
    ap.add_argument("--hold-s", type=float, default=None,
                    help="shorter replays (e.g. 1.0, with a 0.5 s settle) for checking MJX against MuJoCo")
    args = ap.parse_args()
    cfg = None if args.hold_s is None else PhysicsConfig(hold_s=args.hold_s, settle_s=0.5)
    print(json.dumps(bench_physics(8 if args.small else args.n, args.task, tuple(args.backends), args.threads,
                                   cfg=cfg), indent=2))


if __name__ == "__main__":
    main()
