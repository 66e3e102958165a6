"""Does a policy turn towards the bottleneck's orientation as it closes in? Rollouts of trained runs,
with the rotation error (to the bottleneck pose) binned by the distance to it.

    python experiments/diagnostics/rotation_tracking.py runs/mug-op_gen[:gt|:train|:nerf] ... [--starts 20]
    python experiments/diagnostics/rotation_tracking.py --flipped-mug runs/mug-flipped:gt   # a run of flipped_mug.py

Per run, simulator and start set: the median rotation error at the start, in the rollout steps
0-3 cm and 3-8 cm from the bottleneck, the median nearest approach, the share that came within
3 cm, and the closes. The training trajectories turn to within a few degrees of the bottleneck
orientation by 3 cm (printed from the dataset last), so a policy that arrives 100 degrees off sees
views no training image resembles. Evaluation only: it reads the run's policy, task and demo.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

BANDS_M = ((0.0, 0.03), (0.03, 0.08))


def _angles(poses: np.ndarray, bottleneck: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distances (m) and rotation errors (deg, `geometry.rotation_angle`) of `(..., 7)` wxyz_xyz poses
    to the bottleneck."""
    import jax.numpy as jnp
    import jaxlie

    from opgen_jax.geometry import rotation_angle

    P = poses.reshape(-1, 7)
    d = np.linalg.norm(P[:, 4:7].astype(np.float64) - bottleneck[4:7], axis=1)
    a = np.degrees(np.asarray(rotation_angle(jaxlie.SE3(jnp.asarray(P, jnp.float32)),
                                             jaxlie.SE3(jnp.asarray(bottleneck, jnp.float32)))))
    return d.reshape(poses.shape[:-1]), a.reshape(poses.shape[:-1])


def track(run: Path, simulator: str, n_starts: int | None = None) -> list[dict]:
    import jax

    from opgen_jax.evaluate import evaluate_policy
    from opgen_jax.pipeline import Pipeline
    from opgen_jax.policy import Policy
    from opgen_jax.rundir import RunDir, load_config

    cfg = load_config(run)
    ev = dataclasses.replace(cfg.eval, record_trajectory=True, simulator=simulator,
                             n_starts=n_starts or cfg.eval.n_starts,
                             physics=dataclasses.replace(cfg.eval.physics, enabled=False))
    cfg = dataclasses.replace(cfg, eval=ev)
    pipe = Pipeline(cfg, RunDir(run), log=lambda _: None)
    demo = pipe.demo()
    rollouts: dict = {}
    evaluate_policy(Policy.load(run / "policy").act, pipe.task, ev, jax.random.key(0), simulator=pipe.simulator(demo),
                    T_eef_cam=demo.T_eef_cam, intrinsics=demo.intrinsics, rollouts=rollouts)
    b = np.asarray(pipe.task.bottleneck, np.float64)
    rows = []
    for which, r in rollouts.items():
        d, a = _angles(np.asarray(r.trajectory), b)
        reached = np.arange(d.shape[1])[None] <= r.steps[:, None]
        row = {"run": run.name, "simulator": simulator, "starts": which, "n": int(len(r.steps)),
               "start_deg": float(np.median(a[:, 0]))}
        for lo, hi in BANDS_M:
            v = a[reached & (d >= lo) & (d < hi)]
            row[f"{100 * lo:g}-{100 * hi:g}cm_deg"] = float(np.median(v)) if v.size else None
        row.update(nearest_cm=float(np.median(r.nearest) * 100), came_3cm=float(np.mean(r.nearest < 0.03)),
                   closed=int(r.closed.sum()), successes=int(r.success.sum()))
        rows.append(row)
    return rows


def dataset_profile(run: Path) -> dict:
    """The training trajectories' rotation error by the same bands (the labels' own profile)."""
    from opgen_jax.augment.dataset import load_dataset
    from opgen_jax.demo.io import load_demo

    ds = load_dataset(run / "dataset" / "dataset.zarr")
    d, a = _angles(np.asarray(ds.eef_pose), np.asarray(load_demo(run / "demo" / "demo.zarr").bottleneck_pose, np.float64))
    first = np.concatenate([[0], np.asarray(ds.episode_ends)[:-1]])
    out = {"run": run.name, "simulator": "dataset", "starts": "all", "n": int(len(first)), "start_deg": float(np.median(a[first]))}
    for lo, hi in BANDS_M:
        v = a[(d >= lo) & (d < hi)]
        out[f"{100 * lo:g}-{100 * hi:g}cm_deg"] = float(np.median(v)) if v.size else None
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", help="run folder, optionally :gt, :train or :nerf (default gt)")
    p.add_argument("--starts", type=int, default=None, help="rollouts per start set (default: the run's eval.n_starts)")
    p.add_argument("--flipped-mug", action="store_true", help="the runs were made by flipped_mug.py")
    p.add_argument("--json", default=None)
    a = p.parse_args()
    if a.flipped_mug:
        import flipped_mug  # noqa: F401  (next to this file: patches the task registry)
    from opgen_jax.report.tables import markdown_table

    rows = []
    for spec in a.runs:
        path, _, sim = spec.partition(":")
        rows += track(Path(path), sim or "gt", a.starts)
    for path in dict.fromkeys(s.partition(":")[0] for s in a.runs):
        rows.append(dataset_profile(Path(path)))
    fmt = lambda v: "–" if v is None else (f"{v:.0f}" if isinstance(v, float) else str(v))  # noqa: E731
    keys = ["run", "simulator", "starts", "n", "start_deg", "0-3cm_deg", "3-8cm_deg", "nearest_cm", "came_3cm", "closed", "successes"]
    head = ["run", "simulator", "starts", "n", "rot. error at start (°)", "at 0–3 cm (°)", "at 3–8 cm (°)",
            "nearest (cm, median)", "came < 3 cm", "closed", "< 1 cm"]
    cells = [[(f"{r[k]:.2f}" if k == "came_3cm" else f"{r[k]:.1f}" if k == "nearest_cm" else fmt(r[k])) if r.get(k) is not None
              else "–" for k in keys] for r in rows]
    print(markdown_table(head, cells))
    if a.json:
        import json

        Path(a.json).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
