"""The ATG statistics in the run report and the variants table (report/atg_stats.py)."""

import json

from opgen_jax.report.atg_stats import ATG_STATS, atg_stats_section, variant_stats_table
from opgen_jax.report.report import write_run_report


def _run(root, name, task, variant, **extra):
    d = root / name
    (d / "atg").mkdir(parents=True)
    stats = {"variant": variant, "num_trajectories": 7, "dropped": 1, "in_view_fraction": 0.75,
             "axis_miss_median_m": 0.0123, "rot_step_near_goal_mean_deg": 1.5, "collision_fraction": 0.25,
             "collision_fraction_planning_mesh": 0.0, "geodesic_deviation_mean_deg": float("nan"), **extra}
    (d / "atg" / "stats.json").write_text(json.dumps(stats))
    (d / "config.yaml").write_text(f"task:\n  name: {task}\natg:\n  variant: {variant}\n")
    return d


def test_section_formats_and_labels(tmp_path):
    d = _run(tmp_path, "mug-op", "mug", "op")
    text = "\n".join(atg_stats_section(d))
    assert "Variant `op`" in text
    assert "| axis miss median (cm) | 1.23 |" in text  # metres shown in cm
    assert "| collisions, true object (evaluation) | 0.250 |" in text
    assert "| off geodesic mean (°) | – |" in text  # NaN shown as missing
    assert "arm:" not in text  # only the arm variants have arm rows
    d2 = _run(tmp_path, "mug-mp_only", "mug", "mp_only", arm_position_error_max_m=0.02, arm_endpoint_fix_max_deg=3.0)
    assert "| arm: largest position miss (cm) | 2.00 |" in "\n".join(atg_stats_section(d2))
    assert atg_stats_section(tmp_path / "nothing") == []


def test_run_report_shows_the_section(tmp_path):
    d = _run(tmp_path, "mug-op", "mug", "op")
    assert "## Trajectory statistics" in write_run_report(d).read_text()


def test_variant_table_one_row_per_run(tmp_path):
    _run(tmp_path, "mug-no_vrf", "mug", "no_vrf")
    _run(tmp_path, "mug-op", "mug", "op")
    _run(tmp_path / "sub", "drill-no_vrf", "drill", "no_vrf")
    lines = variant_stats_table(tmp_path).splitlines()
    assert len(lines) == 2 + 3 and len(lines[0].split("|")) == 3 + len(ATG_STATS) + 2
    # by task, then in Table II's variant order (op before no_vrf)
    assert [ln.split("|")[1].strip() for ln in lines[2:]] == ["drill-no_vrf", "mug-op", "mug-no_vrf"]
