"""The ATG trajectory statistics (`atg/stats.json`) as report tables: one run, and variants side by side.

`python -m opgen_jax.report.atg_stats RUNS_DIR` prints the variants table of every run below
`RUNS_DIR` (the statistics that explain a Table II result, see docs/ablations.md).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import yaml

from opgen_jax.atg.variants import VARIANTS
from opgen_jax.report.tables import markdown_table

__all__ = ["ATG_STATS", "atg_stats_section", "variant_stats_table", "read_atg_stats"]

# (key in atg/stats.json, column label, format). "true object" is an evaluation statistic: the
# method never sees the true object; everything else is computed from what the method has.
ATG_STATS: tuple[tuple[str, str, str], ...] = (
    ("num_trajectories", "trajectories", "d"),
    ("dropped", "dropped", "d"),
    ("in_view_fraction", "centre in view", ".3f"),
    ("object_in_view_fraction", "object in view (generated mesh)", ".3f"),
    ("axis_miss_median_m", "axis miss median (cm)", "cm"),
    ("axis_miss_p95_m", "axis miss p95 (cm)", "cm"),
    ("rot_step_near_goal_mean_deg", "rot./step 3-8 cm mean (°)", ".2f"),
    ("rot_step_near_goal_p95_deg", "rot./step 3-8 cm p95 (°)", ".2f"),
    ("rot_jitter_median_deg", "jitter median (°)", ".2f"),
    ("geodesic_deviation_mean_deg", "off geodesic mean (°)", ".1f"),
    ("max_step_rotation_deg", "max rot./step (°)", ".1f"),
    ("collision_fraction_planning_mesh", "collisions, generated mesh", ".3f"),
    ("collision_fraction", "collisions, true object (evaluation)", ".3f"),
)


def _fmt(v, f: str) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if f == "cm":
        return f"{100.0 * float(v):.2f}"
    if f == "d":
        return str(int(v))
    return format(float(v), f)


def read_atg_stats(run_dir: str | Path) -> dict | None:
    """The run's `atg/stats.json`, or None when it has none (or it is unreadable)."""
    p = Path(run_dir) / "atg" / "stats.json"
    try:
        return json.loads(p.read_text())
    except (OSError, ValueError):
        return None


def _task_name(run: Path) -> str:
    try:
        cfg = yaml.safe_load((run / "config.yaml").read_text()) or {}
        return str(cfg.get("task", {}).get("name", "?"))
    except (OSError, yaml.YAMLError, AttributeError):
        return "?"


def atg_stats_section(root: str | Path) -> list[str]:
    """Markdown lines of the run's trajectory statistics (empty without `atg/stats.json`)."""
    s = read_atg_stats(root)
    if s is None:
        return []
    rows = [(label, _fmt(s.get(k), f)) for k, label, f in ATG_STATS if k in s]
    if "arm_position_error_max_m" in s:
        rows += [("arm: largest position miss (cm)", _fmt(s["arm_position_error_max_m"], "cm")),
                 ("arm: largest endpoint fix (°)", _fmt(s.get("arm_endpoint_fix_max_deg"), ".1f"))]
    return ["## Trajectory statistics (what explains a Table II result)", "",
            f"Variant `{s.get('variant', '?')}`. Axis miss: distance of the object centre estimate from the "
            "camera's optical axis; rotation per step 3-8 cm from the bottleneck; jitter: angle of each "
            "orientation from the midpoint SLERP of its neighbours; off geodesic: angle from the start-goal "
            "SLERP (docs/ablations.md).", "",
            markdown_table(("statistic", "value"), rows, align="lr"), ""]


def variant_stats_table(runs_dir: str | Path) -> str:
    """One row per run below `runs_dir` with an `atg/stats.json`: task, variant and `ATG_STATS`,
    sorted by task, then variant in Table II's order."""
    rows = []
    for p in sorted(Path(runs_dir).rglob("atg/stats.json")):
        run = p.parent.parent
        s = read_atg_stats(run)
        if s is None:
            continue
        rows.append((run.name, _task_name(run), s.get("variant", "?"), *(_fmt(s.get(k), f) for k, _, f in ATG_STATS)))
    order = {v: i for i, v in enumerate(VARIANTS)}
    rows.sort(key=lambda r: (r[1], order.get(r[2], len(order)), r[2], r[0]))
    return markdown_table(("run", "task", "variant", *(label for _, label, _ in ATG_STATS)), rows,
                          align="lll" + "r" * len(ATG_STATS))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print("usage: python -m opgen_jax.report.atg_stats RUNS_DIR", file=sys.stderr)
        sys.exit(2)
    print(variant_stats_table(sys.argv[1]))
