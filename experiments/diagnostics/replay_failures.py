"""Where a task's label replays fail: the same starts across seeds, and by azimuth and elevation.

    python experiments/diagnostics/replay_failures.py A.json B.json ... [--which omni] [--close-radius 0.007]

Reads replays written by `label_replay.py --json` for ONE task (e.g. one per seed), takes in each
the labelling with the given close radius, and prints: each file's 1 cm success; how many starts
fail in every file, and how many of those each file closes; then the success by the start's
azimuth (degrees about world +z from +x, around the task's object centre) and elevation bands,
pooled over the files. The starts are recomputed from the task and `eval.*` as the evaluation
draws them (`evaluate.starts.eval_starts`), so nothing but the files and the config is needed.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("files", nargs="+", help="label_replay.py --json files of one task")
    ap.add_argument("--which", default="omni", choices=("narrow", "omni"))
    ap.add_argument("--close-radius", type=lambda v: None if v.lower() in ("none", "null") else float(v), default=0.007,
                    help="the labelling to read (augment.close_radius; 'none' reads the paper's rule)")
    args = ap.parse_args(argv)
    import numpy as np

    from opgen_jax.compose import compose_config
    from opgen_jax.errors import OpgenError
    from opgen_jax.evaluate.starts import eval_starts, start_azimuths_deg
    from opgen_jax.rundir import load_task

    outs = [json.loads(Path(f).read_text()) for f in args.files]
    tasks = {o["config"]["task"] for o in outs}
    if len(tasks) != 1:
        print(f"error: the files are of several tasks ({', '.join(sorted(tasks))}); pass one task's replays")
        return 2
    succ = []
    for f, o in zip(args.files, outs, strict=True):
        hit = [r for r in o["labels"].values() if r["augment"]["close_radius"] == args.close_radius]
        if not hit:
            print(f"error: {f} has no labelling with augment.close_radius={args.close_radius}")
            return 2
        succ.append(np.asarray(hit[0]["results"][args.which]["per_rollout"]["success"], bool))
    if len({len(s) for s in succ}) != 1:
        print(f"error: the files have different numbers of {args.which} starts ({sorted({len(s) for s in succ})}); "
              "pass replays made with the same --starts")
        return 2
    S = np.stack(succ)
    try:
        cfg = compose_config([f"task={tasks.pop()}", *[o for o in outs[0]["config"]["overrides"] if o.startswith("eval.")]])
        task = load_task(cfg)
    except OpgenError as e:
        print(f"error: {e}")
        return 2
    ev = cfg.eval
    starts = eval_starts(task, S.shape[1], args.which, ev.seed, half_width_deg=ev.narrow_half_width_deg,
                         perturb_deg=ev.start_perturb_deg)
    # positions only, which do not depend on the camera calibration
    az = start_azimuths_deg(starts, task.object_center)
    rel = starts[:, 4:7] - np.asarray(task.object_center)
    el = np.degrees(np.arcsin(rel[:, 2] / np.linalg.norm(rel, axis=1)))
    for f, s in zip(args.files, S, strict=True):
        print(f"{Path(f).name}: {s.sum()}/{s.size} within 1 cm ({args.which})")
    always = ~S.any(0)
    print(f"fail in every file: {always.sum()} starts")
    worst = (~S).sum(0) >= len(S) - 1
    print(f"fail in all files but at most one: {worst.sum()} starts; closed by each file: "
          + ", ".join(f"{Path(f).name} {int((S[i] & worst).sum())}" for i, f in enumerate(args.files)))
    print("success by azimuth (pooled over the files):")
    for lo in range(-180, 180, 60):
        m = (az >= lo) & (az < lo + 60)
        if m.any():
            print(f"  [{lo:4d}, {lo + 60:4d})°  {m.sum():3d} starts  {S[:, m].mean():.2f}")
    print("success by elevation:")
    for lo, hi in ((-90, 0), (0, 20), (20, 40), (40, 60), (60, 90)):
        m = (el >= lo) & (el < hi)
        if m.any():
            print(f"  [{lo:3d}, {hi:3d})°  {m.sum():3d} starts  {S[:, m].mean():.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
