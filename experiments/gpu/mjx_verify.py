"""MJX physics check against CPU MuJoCo on the mug (run on the GPU machine; see DEVICE.md).

Prints, per stop pose, the success flag and measured lift of both backends, and the MJX times
with and without compilation; writes them to $OUT/mjx_verify.json (or ./mjx_verify.json).

    python experiments/gpu/mjx_verify.py [n_random] [hold_s]
"""

import json
import os
import sys
import time

import jax
import numpy as np
from scipy.spatial.transform import Rotation

from opgen_jax.evaluate import PhysicsConfig
from opgen_jax.evaluate.physics import PhysicsScene, check_skill
from opgen_jax.evaluate.physics_mjx import check_skill_mjx
from opgen_jax.world.tasks import get_task


def offset(pose, d_eef):
    R = Rotation.from_quat(pose[:4], scalar_first=True).as_matrix()
    out = np.array(pose, np.float64)
    out[4:7] = pose[4:7] + R @ np.asarray(d_eef, np.float64)
    return out


def main():
    n_rand = int(sys.argv[1]) if len(sys.argv) > 1 else 13
    hold = float(sys.argv[2]) if len(sys.argv) > 2 else 1.0
    task = get_task("mug")
    cfg = PhysicsConfig(hold_s=hold, settle_s=0.5, backend="mjx")
    rng = np.random.default_rng(0)
    poses = [task.bottleneck, offset(task.bottleneck, (0, 0, -0.03)), offset(task.bottleneck, (0.03, 0, 0))]
    poses += [offset(task.bottleneck, rng.normal(0, 0.012, 3)) for _ in range(n_rand)]
    poses = np.stack(poses)
    scene = PhysicsScene(task, cfg)
    t0 = time.perf_counter()
    ok, vals, _ = check_skill_mjx(task, poses, cfg, scene=scene)
    t_first = time.perf_counter() - t0
    # the timed repeat (no compilation) only on a GPU: on a CPU one replay of the mug takes ~40 min
    t_second, vals2 = None, None
    if jax.default_backend() == "gpu":
        t0 = time.perf_counter()
        _, vals2, _ = check_skill_mjx(task, poses, cfg, scene=scene)
        t_second = time.perf_counter() - t0
    t0 = time.perf_counter()
    ok_c, vals_c, _ = check_skill(task, poses, cfg, scene=scene)
    t_cpu = time.perf_counter() - t0
    for i in range(len(poses)):
        print(f"pose {i:2d}: mjx {ok[i]!s:5} {vals[i]:+.4f} m   mujoco {ok_c[i]!s:5} {vals_c[i]:+.4f} m")
    res = {
        "device": str(jax.devices()[0]), "n": len(poses), "hold_s": hold,
        "mjx_first_s": t_first, "mjx_second_s": t_second, "mujoco_serial_s": t_cpu,
        "flags_agree": int(np.sum(ok == ok_c)), "max_abs_gap_m": float(np.max(np.abs(vals - vals_c))),
        "repeat_identical": None if vals2 is None else bool(np.array_equal(vals, vals2)),
        "mjx": vals.tolist(), "mujoco": vals_c.tolist(), "mjx_ok": ok.tolist(), "mujoco_ok": ok_c.tolist(),
    }
    print(json.dumps({k: v for k, v in res.items() if not isinstance(v, list)}, indent=1))
    with open(os.path.join(os.environ.get("OUT", "."), "mjx_verify.json"), "w") as f:
        json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
