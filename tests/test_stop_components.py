"""experiments/diagnostics/stop_components.py: the stop's parts and their correlation, from results files."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments" / "diagnostics"))
import stop_components  # noqa: E402


def _results(path, lateral, angle, axial):
    per = {"lateral": list(lateral), "angle_deg": list(angle), "axial": list(axial)}
    path.write_text(json.dumps({"task": "mug", "method": "ub", "simulator": "gt",
                                "narrow": {"per_rollout": per}, "omni": {"per_rollout": per}}))
    return str(path)


def test_parts_percentiles_and_correlation(tmp_path):
    ang = np.linspace(1.0, 9.0, 21)
    lat = 0.002 * ang  # beside the axis in proportion to the turn: r = 1
    ax = -np.full(21, 0.006)
    lat_nan = np.concatenate([lat, [np.nan]])  # a rollout that never closed is left out
    f = _results(tmp_path / "r.json", lat_nan, np.concatenate([ang, [3.0]]), np.concatenate([ax, [np.nan]]))
    (row, _) = stop_components.rows({f: json.loads(open(f).read())})
    assert row[:3] == ("mug ub (gt)", "narrow", 21)
    assert row[3] == "0.60 / 0.60 / 0.60"  # cm before the bottleneck
    assert row[4] == " / ".join(f"{x:.2f}" for x in np.percentile(lat * 100, [10, 50, 90]))
    assert row[6] == "1.00"
    run = tmp_path / "rung=ub_crop" / "eval_nerf"  # in a run folder the row names the run
    run.mkdir(parents=True)
    g = _results(run / "results.json", lat_nan, np.concatenate([ang, [3.0]]), np.concatenate([ax, [np.nan]]))
    assert stop_components.rows({g: json.loads(open(g).read())})[0][0] == "rung=ub_crop: mug ub (gt)"
    md = tmp_path / "t.md"
    assert stop_components.main([f, "--md", str(md)]) == 0 and md.read_text().count("\n") == 4
    # evaluations record a never-closed rollout's last pose as finite numbers: its `closed` flag
    # keeps it out of the stops
    per = {"lateral": [*lat, 0.5], "angle_deg": [*ang, 170.0], "axial": [*ax, 0.3], "closed": [True] * 21 + [False]}
    h = tmp_path / "c.json"
    h.write_text(json.dumps({"task": "mug", "method": "ub", "simulator": "gt", "narrow": {"per_rollout": per}}))
    (row,) = stop_components.rows({str(h): json.loads(h.read_text())})
    assert row[2] == 21 and row[3] == "0.60 / 0.60 / 0.60" and row[6] == "1.00"


def test_missing_inputs_are_clear_errors(tmp_path, capsys):
    assert stop_components.main([str(tmp_path / "none.json")]) == 2
    assert "does not exist" in capsys.readouterr().err
    bad = tmp_path / "old.json"
    bad.write_text(json.dumps({"narrow": {"n": 3}}))
    with pytest.raises(ValueError, match="no per-rollout"):
        stop_components.rows({str(bad): json.loads(bad.read_text())})
    assert stop_components.main([str(bad)]) == 2
    assert "no per-rollout" in capsys.readouterr().err


def test_by_direction_finds_the_coupled_pair(tmp_path):
    """Signed stops whose y offset follows the tilt about x (0.4 cm per degree) and whose x offset is
    noise: the coupled pair's fit recovers the slope with r ~ 1, the control pairs do not."""
    rng = np.random.default_rng(0)
    n = 200
    turn = rng.normal(0, 3.0, (n, 3))
    off = np.stack([rng.normal(0, 0.003, n), 0.004 * turn[:, 0]], axis=1)  # m; y = 0.4 cm/deg * turn x
    per = {"lateral": list(np.linalg.norm(off, axis=1)), "angle_deg": list(np.linalg.norm(turn, axis=1)),
           "axial": [-0.006] * n, "offset_xy": off.tolist(), "turn_deg": turn.tolist(), "closed": [True] * n}
    f = tmp_path / "r.json"
    f.write_text(json.dumps({"task": "mug", "method": "ub", "simulator": "gt", "narrow": {"per_rollout": per}}))
    (row,) = stop_components.direction_rows({str(f): json.loads(f.read_text())})
    slope, r = (float(v) for v in row[3].split(", "))
    assert abs(slope - 0.4) < 1e-6 and r > 0.999
    assert all(abs(float(c.split(", ")[1])) < 0.2 for c in row[4:])
    md = tmp_path / "t.md"
    assert stop_components.main([str(f), "--md", str(md)]) == 0 and "By direction" in md.read_text()
