"""The generated geometry where the policy decides, per run: a table from `generation/metrics.json`.

Issue 15's check ("the training images near the bottleneck within 3 % of the true silhouette
area") read off the files a sweep of `opgen generate` (or `opgen run`) wrote:

    python -m opgen_jax.report.geometry runs/ [--tolerance 0.03]

prints one markdown row per run folder below `runs/` (task, generator's own near ratio, the
training images' near ratio and IoU, far ratio and IoU, centre error, Chamfer distance), with a
mark on each near ratio outside 1 ± tolerance. Every number is an evaluation measurement that the
generation stage wrote (docs/geometry.md says which renderer and poses each comes from).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from opgen_jax.errors import OpgenError
from opgen_jax.report.tables import markdown_table, task_sort_key

__all__ = ["geometry_rows", "geometry_table", "HEADER"]

HEADER = ("task", "run", "generator near ratio", "training near ratio", "IoU near", "training far ratio",
          "IoU far", "centre error (cm)", "Chamfer (cm)")


def _task(run: Path) -> str:
    import yaml

    try:
        return str(yaml.safe_load((run / "config.yaml").read_text())["task"]["name"])
    except (OSError, KeyError, TypeError, yaml.YAMLError):
        return "?"


def geometry_rows(runs_dir: str | os.PathLike) -> list[dict]:
    """One dict per `generation/metrics.json` below `runs_dir` that has the training silhouettes:
    {task, run, gen_near, near, iou_near, far, iou_far, centre_cm, chamfer_cm} (None where absent),
    sorted by task."""
    root = Path(runs_dir)
    if not root.is_dir():
        raise OpgenError(f"{root} is not a folder: give the folder that holds the run folders")
    out = []
    for mp in sorted(root.rglob("generation/metrics.json")):
        run = mp.parent.parent
        try:
            m = json.loads(mp.read_text())
        except (OSError, ValueError):
            continue
        t = m.get("training") if isinstance(m, dict) else None
        if not isinstance(t, dict) or not isinstance(t.get("near"), dict):
            continue
        far = t.get("far") or {}
        gen = m.get("near_bottleneck_generator") or {}
        chamfer = (m.get("mesh") or {}).get("chamfer_to_true_m")
        centre = m.get("center_error_m")
        out.append({"task": _task(run), "run": os.path.relpath(run, root), "gen_near": gen.get("area_ratio"),
                    "near": t["near"].get("area_ratio"), "iou_near": t["near"].get("iou"),
                    "far": far.get("area_ratio"), "iou_far": far.get("iou"),
                    "centre_cm": None if centre is None else 100 * centre,
                    "chamfer_cm": None if chamfer is None else 100 * chamfer})
    return sorted(out, key=lambda r: (task_sort_key(r["task"]), r["run"]))


def geometry_table(rows: list[dict], tolerance: float = 0.03) -> str:
    """The markdown table of `geometry_rows`; a near ratio outside 1 ± tolerance is marked ✗."""
    def f(v, nd=3):
        return "–" if v is None else f"{v:.{nd}f}"

    def near(v):
        return f(v) + ("" if v is None or abs(v - 1) <= tolerance else " ✗")

    body = [(r["task"], r["run"], near(r["gen_near"]), near(r["near"]), f(r["iou_near"]), f(r["far"]),
             f(r["iou_far"]), f(r["centre_cm"], 1), f(r["chamfer_cm"], 2)) for r in rows]
    return markdown_table(HEADER, body, align="ll" + "r" * (len(HEADER) - 2))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Generated geometry near the bottleneck, per run (generation/metrics.json).")
    p.add_argument("runs_dir")
    p.add_argument("--tolerance", type=float, default=0.03, help="near-ratio band marked as within (default 0.03)")
    a = p.parse_args(argv)
    try:
        rows = geometry_rows(a.runs_dir)
    except OpgenError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if not rows:
        print(f"error: no generation/metrics.json with training silhouettes below {a.runs_dir} "
              "(run `opgen generate` first)", file=sys.stderr)
        return 2
    print(geometry_table(rows, a.tolerance))
    n_in = sum(r["near"] is not None and abs(r["near"] - 1) <= a.tolerance for r in rows)
    print(f"\n{n_in} of {len(rows)} runs: training near ratio within 1 ± {a.tolerance:g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
