"""The geometry table reads the training silhouettes that the generation stage wrote."""

import json

import pytest

from opgen_jax.report.geometry import geometry_rows, geometry_table, main


def _run(root, name, task, near, far=None, centre=None):
    d = root / name
    (d / "generation").mkdir(parents=True)
    (d / "config.yaml").write_text(f"task:\n  name: {task}\n")
    m = {"training": {"near": {"area_ratio": near, "iou": 0.9}, "far": {"area_ratio": far, "iou": 0.7}},
         "near_bottleneck_generator": {"area_ratio": 0.99}, "center_error_m": centre, "mesh": {"chamfer_to_true_m": 0.01}}
    (d / "generation" / "metrics.json").write_text(json.dumps(m))


def test_rows_sorted_by_task_and_marks_outside_tolerance(tmp_path, capsys):
    _run(tmp_path, "b", "mug", 1.031, 1.2, 0.019)
    _run(tmp_path, "a", "drill", 0.98, None, None)
    (tmp_path / "c" / "generation").mkdir(parents=True)  # a run without training silhouettes: left out
    (tmp_path / "c" / "generation" / "metrics.json").write_text(json.dumps({"psnr": 20.0}))
    rows = geometry_rows(tmp_path)
    assert [r["task"] for r in rows] == ["drill", "mug"]  # the paper's task order
    assert rows[1]["near"] == 1.031 and abs(rows[1]["centre_cm"] - 1.9) < 1e-9 and rows[0]["far"] is None
    table = geometry_table(rows, tolerance=0.03)
    assert "1.031 ✗" in table and "0.980 |" in table and "0.980 ✗" not in table
    assert "| – |" in table  # the missing far ratio and centre error
    assert main([str(tmp_path), "--tolerance", "0.05"]) == 0
    out = capsys.readouterr().out
    assert "1.031 ✗" not in out and "2 of 2 runs" in out


def test_no_runs_is_a_clear_error(tmp_path, capsys):
    assert main([str(tmp_path)]) == 2
    assert "no generation/metrics.json" in capsys.readouterr().err
    assert main([str(tmp_path / "missing")]) == 2
    assert "is not a folder" in capsys.readouterr().err


def test_results_table_names_the_simulator_only_when_mixed():
    from opgen_jax.report.tables import results_table

    s = {"n": 10, "successes": 3, "sr": 0.3, "wci": [0.1, 0.6], "dist_mean": 0.02, "collisions": 0}
    one = results_table([{"task": "mug", "method": "op_gen", "variant": "op", "narrow": s}])
    assert "simulator" not in one
    both = results_table([{"task": "mug", "method": "op_gen", "variant": "op", "narrow": s, "simulator": "gt"},
                          {"task": "mug", "method": "op_gen", "variant": "op", "narrow": s, "simulator": "nerf"}])
    assert "| simulator |" in both and "| nerf | narrow |" in both and "| gt | narrow |" in both


def test_results_table_run_column_tells_two_runs_of_one_method_apart():
    from opgen_jax.report.tables import results_table

    s = {"n": 10, "successes": 3, "sr": 0.3, "wci": [0.1, 0.6], "dist_mean": 0.02, "collisions": 0}
    res = [{"task": "mug", "method": "op_gen", "variant": "op", "narrow": s}] * 2
    assert "| run |" not in results_table(res)
    t = results_table(res, names=["rung=hull", "rung=hull_tex"])
    rows = [ln for ln in t.splitlines() if "narrow" in ln]
    assert rows[0].startswith("| rung=hull |") and rows[1].startswith("| rung=hull_tex |")
    with pytest.raises(ValueError, match="2 results"):
        results_table(res, names=["one"])
