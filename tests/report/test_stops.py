"""Stop-distance summary and histogram on constructed results."""

import json

import numpy as np
import pytest

from opgen_jax.errors import OpgenError
from opgen_jax.report.stops import main, plot_stop_distances, stop_distances, stop_summary


def _results(narrow, omni):
    return {"task": "mug", "method": "op_gen", "generator": "hull",
            "narrow": {"per_rollout": {"distance": list(narrow)}}, "omni": {"per_rollout": {"distance": list(omni)}}}


def test_summary_counts_the_knife_edge():
    d = np.array([0.002, 0.009, 0.0101, 0.012, 0.014, 0.02, 0.031, 0.05])
    s = stop_summary(d)
    assert s["n"] == 8 and s["within"] == pytest.approx(2 / 8)
    assert s["just_outside"] == pytest.approx(3 / 8)  # 1.01, 1.2, 1.4 cm
    assert s["beyond_3x"] == pytest.approx(2 / 8)  # 3.1, 5 cm
    assert s["median_cm"] == pytest.approx(100 * np.median(d))
    assert stop_summary([]) == {"n": 0}


def test_missing_per_rollout_is_one_clear_error():
    with pytest.raises(OpgenError, match="narrow.per_rollout.distance"):
        stop_distances({"narrow": {"sr": 0.5}})


def test_figure_and_cli(tmp_path, capsys):
    rng = np.random.default_rng(0)
    res = _results(rng.uniform(0.005, 0.02, 20), rng.uniform(0.005, 0.04, 20))
    assert set(stop_distances(res)) == {"narrow", "omni"}
    png = plot_stop_distances({"a": res}, tmp_path / "s.png")
    assert png.stat().st_size > 1000
    f = tmp_path / "results.json"
    f.write_text(json.dumps(res))
    assert main([str(f), "--out", str(tmp_path / "cli.png")]) == 0
    out = capsys.readouterr().out
    assert "mug/op_gen/hull narrow" in out and (tmp_path / "cli.png").exists()
