"""How much neighbouring trajectories agree on the orientation near the goal (CPU diagnostic).

A policy that memorises its dataset (`label_replay.py`) acts on the labels of the dataset pose
nearest to where it is. Where two trajectories pass close to each other but hold the camera at
different rolls, the labels around that place disagree about how to turn, and a policy that follows
one of them arrives at the other's orientation or beside it. This script measures that disagreement
on a config's ATG trajectories (planned on the task's true mesh, as `label_replay.py` plans them):
for every pose in a distance band from the bottleneck, the nearest pose *of another trajectory* by
position, the angle between the two orientations, and the angle between their next-step rotations
(the rotation part of the action labels, `E_i^-1 E_{i+1}`). Per band it also gives every pose's own
angle to the bottleneck's orientation (how much turning is left) and the size of its next-step
rotation (how much its label turns).

    python experiments/diagnostics/roll_agreement.py preset=paper task=drill [overrides] [--json f.json]

Run it twice (e.g. with `atg.anchor_orientation=geodesic` and `=arm`) to compare two rules.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

BANDS_M = ((0.01, 0.03), (0.03, 0.08), (0.08, 0.15))


def agreement(poses, ends, bottleneck, bands=BANDS_M) -> dict:
    """Per distance band (m from the bottleneck): the pose count and the median / p90 of the
    nearest other-trajectory pose's distance (m), orientation angle (deg) and next-step rotation
    difference (deg)."""
    import numpy as np
    from scipy.spatial import cKDTree
    from scipy.spatial.transform import Rotation

    poses = np.asarray(poses, np.float64)
    ends = np.asarray(ends, np.int64)
    traj = np.repeat(np.arange(len(ends)), np.diff(np.concatenate([[0], ends])))
    last = np.zeros(len(poses), bool)
    last[ends - 1] = True
    R = Rotation.from_quat(poses[:, [1, 2, 3, 0]])  # wxyz -> xyzw
    nxt = np.minimum(np.arange(len(poses)) + 1, len(poses) - 1)
    step = (R.inv() * R[nxt]).as_rotvec()  # body-frame next-step rotation (the action's)
    step[last] = 0.0
    d = np.linalg.norm(poses[:, 4:7] - np.asarray(bottleneck, np.float64)[4:7], axis=-1)
    tree = cKDTree(poses[:, 4:7])
    R_goal = Rotation.from_quat(np.asarray(bottleneck, np.float64)[[1, 2, 3, 0]])
    to_goal = np.rad2deg((R.inv() * R_goal).magnitude())
    step_size = np.rad2deg(np.linalg.norm(step, axis=-1))
    out = {}
    for lo, hi in bands:
        idx = np.flatnonzero((d >= lo) & (d < hi) & ~last)
        rows = []
        for i in idx:
            k = 16
            while True:  # the nearest pose of another trajectory
                dist, j = tree.query(poses[i, 4:7], k=min(k, len(poses)))
                other = traj[j] != traj[i]
                if other.any() or k >= len(poses):
                    break
                k *= 4
            if not other.any():
                continue
            jj = j[np.argmax(other)]
            ang = np.rad2deg((R[i].inv() * R[jj]).magnitude())
            dstep = np.rad2deg(np.linalg.norm(step[i] - step[jj]))
            rows.append((dist[np.argmax(other)], ang, dstep))
        a = np.asarray(rows, np.float64).reshape(-1, 3)
        med, p90 = (np.percentile(a, q, axis=0) if len(a) else np.full(3, np.nan) for q in (50, 90))
        own = np.stack([to_goal[idx], step_size[idx]], axis=-1)
        o_med, o_p90 = (np.percentile(own, q, axis=0) if len(own) else np.full(2, np.nan) for q in (50, 90))
        out[f"{100 * lo:g}-{100 * hi:g} cm"] = {
            "poses": int(len(a)),
            "neighbour_m": {"median": float(med[0]), "p90": float(p90[0])},
            "orientation_deg": {"median": float(med[1]), "p90": float(p90[1])},
            "step_rotation_diff_deg": {"median": float(med[2]), "p90": float(p90[2])},
            "to_goal_deg": {"median": float(o_med[0]), "p90": float(o_p90[0])},
            "step_rotation_deg": {"median": float(o_med[1]), "p90": float(o_p90[1])},
        }
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("overrides", nargs="*", help="config overrides, e.g. preset=paper task=drill")
    ap.add_argument("--json", type=Path, default=None, help="write the result here")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import numpy as np
    from label_replay import trajectories

    from opgen_jax.compose import compose_config
    from opgen_jax.pipeline import Pipeline
    from opgen_jax.rundir import RunDir

    cfg = compose_config(args.overrides)
    with tempfile.TemporaryDirectory() as tmp:
        pipe = Pipeline(cfg, RunDir(Path(tmp) / "run"), log=lambda _: None)
        poses, ends, _ = trajectories(pipe)
        b = np.asarray(pipe.demo().bottleneck_pose, np.float64)
    res = {"config": {"overrides": args.overrides, "anchor_orientation": cfg.atg.anchor_orientation,
                      "variant": cfg.atg.variant}, "bands": agreement(poses, ends, b)}
    for band, r in res["bands"].items():
        print(f"{band:>9}: {r['poses']:5d} poses, neighbour {100 * r['neighbour_m']['median']:.2f} cm, "
              f"orientation {r['orientation_deg']['median']:.1f}° (p90 {r['orientation_deg']['p90']:.1f}°), "
              f"next-step rotation diff {r['step_rotation_diff_deg']['median']:.2f}° "
              f"(p90 {r['step_rotation_diff_deg']['p90']:.2f}°); own: to the goal's orientation "
              f"{r['to_goal_deg']['median']:.1f}° (p90 {r['to_goal_deg']['p90']:.1f}°), step rotation "
              f"{r['step_rotation_deg']['median']:.2f}° (p90 {r['step_rotation_deg']['p90']:.2f}°)")
    if args.json:
        args.json.write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
