"""Where rollouts stop: the summary on hand-computed inputs, closing inferred from old results, the run
report's and `opgen table`'s sections, and clear notes for results without per-rollout data."""

import json

import numpy as np
import pytest

from opgen_jax.errors import OpgenError
from opgen_jax.report.report import write_run_report, write_table_report
from opgen_jax.report.stops import (
    main,
    plot_stop_cdf,
    plot_stop_distances,
    stop_closed,
    stop_distances,
    stop_summary,
)
from tests.report._runs import make_run, parse_table

# Ten rollouts: eight closed at these distances (cm); #8 ran to the step limit 30 cm out, #9 to it
# 0.4 cm out (it never closed, so it is no success however near it got).
D_CM = [0.2, 0.9, 1.01, 1.2, 1.4, 1.8, 2.5, 5.0, 30.0, 0.4]
CLOSED = [True] * 8 + [False, False]
STEPS = [50, 60, 70, 80, 90, 100, 110, 120, 300, 300]
# By hand, of the eight closed: median (1.2 + 1.4) / 2 = 1.3; p10 at rank 0.7: 0.2 + 0.7 * 0.7 = 0.69;
# p90 at rank 6.3: 2.5 + 0.3 * 2.5 = 3.25. Shares of all ten: < 1 cm 2, < 1.5 cm 5, < 2 cm 6, < 3 cm 7.
ORACLE = {"n": 10, "n_closed": 8, "never_closed": 0.2, "median_cm": 1.3, "q10_cm": 0.69, "q90_cm": 3.25,
          "within": 0.2, "within_1cm": 0.2, "within_1.5cm": 0.5, "within_2cm": 0.6, "within_3cm": 0.7}
ORACLE_ROW = ["10", "8", "1.30", "0.69", "3.25", "20%", "50%", "60%", "70%", "20%", "–", "–"]


def set_with_rollouts(d_cm, closed, steps, *, with_closed=True):
    d = np.asarray(d_cm) / 100
    ok = np.asarray(closed) & (d < 0.01)
    per = {"success": ok.tolist(), "distance": d.tolist(), "steps": list(steps), "collision": [False] * len(d),
           "physical": None}
    if with_closed:
        per["closed"] = list(closed)
    return {"n": len(d), "successes": int(ok.sum()), "sr": float(ok.mean()), "wci": [0.0, 1.0],
            "dist_mean": float(d.mean()), "closed": int(np.sum(closed)), "collisions": 0,
            "physical_successes": None, "per_rollout": per}


def results(narrow, omni=None, **kw):
    r = {"task": "mug", "method": "op_gen", "generator": "hull", "variant": "op", "narrow": narrow}
    if omni is not None:
        r["omni"] = omni
    return {**r, **kw}


def test_summary_matches_the_hand_computation():
    s = stop_summary(np.asarray(D_CM) / 100, closed=np.asarray(CLOSED))
    for k, v in ORACLE.items():
        assert s[k] == pytest.approx(v), k
    # unknown closing: every distance counts as a stop
    s = stop_summary(np.array([0.002, 0.009, 0.012, 0.05]))
    assert s["never_closed"] is None and s["within_1cm"] == 0.5 and s["median_cm"] == pytest.approx(1.05)
    assert stop_summary([]) == {"n": 0}
    none = stop_summary([0.1, 0.2], closed=np.array([False, False]))
    assert none["median_cm"] is None and none["never_closed"] == 1.0 and none["within_3cm"] == 0.0


def test_stop_geometry_shares_and_angle():
    # the nearest approach of each rollout (cm): #9 came within 1 cm without closing, #3 passed 0.8 cm
    # and closed 1.2 cm out; angles at the stop: median of the eight closed = (20 + 30) / 2
    nearest = np.array([0.2, 0.9, 1.01, 0.8, 1.4, 1.8, 2.5, 5.0, 30.0, 0.4]) / 100
    angle = np.array([5.0, 10.0, 15.0, 20.0, 30.0, 60.0, 90.0, 170.0, 1.0, 2.0])
    s = stop_summary(np.asarray(D_CM) / 100, closed=np.asarray(CLOSED), nearest=nearest, angle_deg=angle)
    assert s["came_within"] == pytest.approx(0.4) and s["within"] == pytest.approx(0.2)
    assert s["angle_median_deg"] == pytest.approx(25.0)
    per = set_with_rollouts(D_CM, CLOSED, STEPS)
    per["per_rollout"].update(nearest=nearest.tolist(), angle_deg=angle.tolist())
    from opgen_jax.report.stops import stop_row, stop_summaries

    row = stop_row(stop_summaries(results(per))["narrow"])
    assert row[-2:] == ["40%", "25"]
    per["per_rollout"]["nearest"] = nearest[:3].tolist()  # malformed: left out, not an error
    assert stop_summaries(results(per))["narrow"]["came_within"] is None


def test_closing_is_read_or_inferred_from_the_step_limit():
    s = set_with_rollouts(D_CM, CLOSED, STEPS)
    np.testing.assert_array_equal(stop_closed(s), CLOSED)
    old = set_with_rollouts(D_CM, CLOSED, STEPS, with_closed=False)  # results from before per_rollout.closed
    np.testing.assert_array_equal(stop_closed(old), CLOSED)
    old["closed"] = 9  # two rollouts at the limit but one never-closed: no inference
    assert stop_closed(old) is None
    old["closed"] = 10
    assert stop_closed(old).all()
    del old["closed"]
    assert stop_closed(old) is None


def test_missing_per_rollout_is_one_clear_error():
    with pytest.raises(OpgenError, match="narrow.per_rollout.distance"):
        stop_distances({"narrow": {"sr": 0.5}})


def test_run_report_section(tmp_path):
    run = make_run(tmp_path, "r", task="mug", method="op_gen", generator="hull", narrow=(2, 10), omni=(0, 4))
    res = results(set_with_rollouts(D_CM, CLOSED, STEPS, with_closed=False),
                  set_with_rollouts([4.0, 6.0, 8.0, 2.0], [True] * 4, [10, 20, 30, 40]))
    (run / "eval" / "results.json").write_text(json.dumps(res))
    (run / "dataset").mkdir()
    (run / "dataset" / "summary.json").write_text(json.dumps({
        "num_points": 100, "label_onset_m": {"median": 0.009, "min": 0.007, "max": 0.0099, "episodes": 5, "never": 0},
        "near_spacing_mm": {"radius_m": 0.03, "median": 3.1, "min": 2.9, "max": 3.3, "steps": 40}}))
    md = write_run_report(run, videos=0).read_text()
    header, rows = parse_table(md, "## Where rollouts stop")
    assert header == ["starts", "n", "closed", "median (cm)", "p10 (cm)", "p90 (cm)", "< 1 cm", "< 1.5 cm",
                      "< 2 cm", "< 3 cm", "never closed", "came < 1 cm", "angle at close (°)"]
    assert rows["narrow"] == ORACLE_ROW
    # omni by hand: median of 2, 4, 6, 8 = 5; p10 at rank 0.3: 2.6; p90 at rank 2.7: 7.4; < 3 cm: 1 of 4
    assert rows["omni"] == ["4", "4", "5.00", "2.60", "7.40", "0%", "0%", "0%", "25%", "0%", "–", "–"]
    assert (run / "report" / "stops.png").stat().st_size > 1000 and "](stops.png)" in md
    assert "label first turns on a median 0.90 cm" in md and "median 3.10 mm apart" in md


@pytest.mark.parametrize("case", ["old", "missing", "malformed"])
def test_run_report_notes_results_without_stops(tmp_path, case):
    run = make_run(tmp_path, "r", task="mug", method="op_gen", narrow=(2, 10))  # no per_rollout: old results
    if case == "missing":
        (run / "eval" / "results.json").unlink()
    if case == "malformed":  # three closed flags for two distances
        bad = set_with_rollouts([1.0, 2.0], [True, True], [5, 6])
        bad["per_rollout"]["closed"] = [True, True, False]
        (run / "eval" / "results.json").write_text(json.dumps(results(bad)))
    md = write_run_report(run, videos=0).read_text()
    i = md.index("## Where rollouts stop")
    want = {"old": "no per-rollout distances", "missing": "no eval/results.json",
            "malformed": "stop distances unreadable: OpgenError"}[case]
    assert want in md[i:].split("##")[1]
    assert not (run / "report" / "stops.png").exists()


def test_table_report_section_and_figure(tmp_path):
    root = tmp_path / "runs"
    for name, d in (("a", D_CM), ("b", [0.5, 0.8, 2.0, 4.0])):
        run = make_run(root, name, task="mug", method="op_gen", generator="hull", narrow=(1, 4))
        n = len(d)
        res = results(set_with_rollouts(d, CLOSED if n == 10 else [True] * n, STEPS if n == 10 else [9] * n))
        (run / "eval" / "results.json").write_text(json.dumps(res))
    make_run(root, "old", task="mug", method="op_gen", generator="hull", narrow=(1, 4))
    md = write_table_report(root, videos=0).read_text()
    sec = md[md.index("## Where rollouts stop"):]
    lines = sec.split("\n\n")[2].splitlines()[2:]  # the table body
    cells = {tuple(c.strip() for c in ln.strip("|").split("|"))[:2]: [c.strip() for c in ln.strip("|").split("|")][2:]
             for ln in lines}
    assert set(cells) == {("a", "narrow"), ("b", "narrow")}
    assert cells[("a", "narrow")] == ORACLE_ROW
    # b by hand: median (0.8 + 2) / 2 = 1.4; p10 0.5 + 0.3 * 0.3 = 0.59; p90 2 + 0.7 * 2 = 3.4
    assert cells[("b", "narrow")] == ["4", "4", "1.40", "0.59", "3.40", "50%", "50%", "50%", "75%", "0%", "–", "–"]
    assert "Without per-rollout distances (results written before them): old." in sec
    assert (root / "report" / "stops_cdf.png").stat().st_size > 1000


def test_figures_and_cli(tmp_path, capsys):
    res = results(set_with_rollouts(D_CM, CLOSED, STEPS), set_with_rollouts([1.0, 3.0], [True, False], [5, 300]))
    assert plot_stop_distances({"a": res}, tmp_path / "s.png").stat().st_size > 1000
    assert plot_stop_cdf({"a": res, "b": res}, tmp_path / "c.png").stat().st_size > 1000
    f = tmp_path / "results.json"
    f.write_text(json.dumps(res))
    assert main([str(f), "--out", str(tmp_path / "cli.png")]) == 0
    out = capsys.readouterr().out
    assert "mug/op_gen/hull narrow" in out and '"within_1.5cm": 0.5' in out and (tmp_path / "cli.png").exists()


def test_stop_geometry_figure_in_the_run_report(tmp_path):
    from opgen_jax.report.stops import plot_stop_geometry

    run = make_run(tmp_path, "r", task="mug", method="op_gen", generator="hull", narrow=(2, 10))
    res = results(set_with_rollouts(D_CM, CLOSED, STEPS))
    per = res["narrow"]["per_rollout"]
    n = len(D_CM)
    per.update(lateral=[0.004] * n, axial=[-d / 100 for d in D_CM], angle_deg=[30.0] * n,
               angle_at={"8cm": [50.0] * n, "5cm": [40.0] * (n - 1) + [None], "3cm": [None] * n})
    (run / "eval" / "results.json").write_text(json.dumps(res))
    md = write_run_report(run, videos=0).read_text()
    png = run / "report" / "stops_geometry.png"
    assert png.stat().st_size > 1000 and "](stops_geometry.png)" in md
    # results from before the stop geometry existed: no figure, no link, no error
    for key in ("lateral", "axial", "angle_deg"):
        del per[key]
    assert plot_stop_geometry(res, tmp_path / "old.png") is None and not (tmp_path / "old.png").exists()
    (run / "eval" / "results.json").write_text(json.dumps(res))
    png.unlink()
    assert "stops_geometry" not in write_run_report(run, videos=0).read_text() and not png.exists()
