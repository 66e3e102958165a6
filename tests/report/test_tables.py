"""Tables I and II aggregated from synthetic run folders: pooled counts, Wilson from the sums, '–', skipped runs."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.stats import binomtest

from opgen_jax.report.report import SCAN_VIEWS_PER_S, scan_runs, write_table_report
from tests.report._runs import make_run, parse_cell, parse_table


def wilson_pct(k: int, n: int) -> tuple[float, float]:
    """Independent oracle: scipy's Wilson interval, in percent."""
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    return 100 * ci.low, 100 * ci.high


@pytest.fixture
def sweep(tmp_path):
    root = tmp_path / "runs"
    # op_gen on mug, two seeds: pooled narrow 3+5 of 10+10, omni 2 of 10 + 0 of 5
    make_run(root, "mug-op_gen-0", task="mug", method="op_gen", generator="hull", seed=0, narrow=(3, 10, 0.02),
             omni=(2, 10, 0.04), metrics={"ssim_object": 0.9, "ssim_object_opposite": 0.8}, demo_frames=100,
             demo_stage_s=3.0)
    make_run(root, "mug-op_gen-1", task="mug", method="op_gen", generator="hull", seed=1, narrow=(5, 10, 0.01),
             omni=(0, 5, 0.10), metrics={"ssim_object": 0.85}, demo_frames=140, demo_stage_s=5.0)
    # no_aug on drill only (so mug/no_aug is missing), Omni missing
    make_run(root, "drill-no_aug", task="drill", method="no_aug", narrow=(0, 10, 0.3))
    # UB on mug with a 600-view scan
    make_run(root, "mug-ub", task="mug", method="ub", generator="scan", narrow=(9, 10), omni=(8, 10),
             demo_frames=100, scan_views=600, metrics={"ssim": 0.97, "ssim_opposite": 0.95})
    # op_gen with the oracle generator: its own column
    make_run(root, "mug-op_gen-oracle", task="mug", method="op_gen", generator="oracle", narrow=(7, 10), omni=(6, 10))
    # Table II: a linear variant on two tasks and an op_gen op run on drill
    make_run(root, "mug-linear", task="mug", method="op_gen", generator="hull", variant="linear",
             narrow=(10, 10, 0.005), omni=(9, 10, 0.007))
    make_run(root, "drill-linear", task="drill", method="op_gen", generator="hull", variant="linear",
             narrow=(4, 10, 0.02), omni=(3, 20, 0.08))
    make_run(root, "drill-op_gen", task="drill", method="op_gen", generator="hull", narrow=(6, 10, 0.03),
             omni=(6, 10, 0.03))
    # broken ones
    bad = make_run(root, "corrupt", task="mug", method="spartn", narrow=(1, 10))
    (bad / "eval" / "results.json").write_text('{"task": "mug", "meth')
    make_run(root, "too-many", task="mug", method="spartn", narrow=(11, 10))
    (root / "unfinished").mkdir()
    (root / "unfinished" / "config.yaml").write_text("task:\n  name: mug\n")
    # hydra's own config files are not runs
    (root / ".hydra").mkdir()
    (root / ".hydra" / "config.yaml").write_text("x: 1\n")
    return root


def test_table1_pools_seeds_and_recomputes_wilson(sweep):
    md = write_table_report(sweep, videos=0).read_text()
    header, rows = parse_table(md, "## Table I")
    col = {h: i for i, h in enumerate(header[1:])}
    # the paper's method order, Narrow block then Omni block, the oracle column after OP-Gen
    assert header[1:] == [f"{w}: {m}" for w in ("Narrow", "Omni")
                          for m in ("No Aug", "OP-Gen (ours)", "OP-Gen [oracle]", "UB")]
    assert list(rows)[:2] == ["drill", "mug"]  # the paper's task order

    sr, lo, hi, k, n = parse_cell(rows["mug"][col["Narrow: OP-Gen (ours)"]])
    assert (k, n) == (8, 20) and sr == 40.0
    olo, ohi = wilson_pct(8, 20)
    assert lo == pytest.approx(olo, abs=0.06) and hi == pytest.approx(ohi, abs=0.06)
    # pooling the counts is not averaging the per-seed intervals
    assert lo != pytest.approx((wilson_pct(3, 10)[0] + wilson_pct(5, 10)[0]) / 2, abs=0.5)

    sr, lo, hi, k, n = parse_cell(rows["mug"][col["Omni: OP-Gen (ours)"]])
    assert (k, n) == (2, 15) and sr == pytest.approx(100 * 2 / 15, abs=0.05)
    assert (lo, hi) == pytest.approx(wilson_pct(2, 15), abs=0.06)

    # drill's op_gen run is variant op: in Table I too; the linear ablation runs are not
    assert parse_cell(rows["drill"][col["Narrow: OP-Gen (ours)"]])[3:] == (6, 10)
    # Average pools both tasks
    assert parse_cell(rows["**Average**"][col["Narrow: OP-Gen (ours)"]])[3:] == (14, 30)
    assert parse_cell(rows["**Average**"][col["Omni: OP-Gen (ours)"]])[3:] == (8, 25)
    assert not rows["**Average**"][col["Narrow: OP-Gen (ours)"]].endswith("†")
    # missing: no_aug on mug, no_aug's Omni everywhere, UB on drill (its Average marked †)
    assert rows["mug"][col["Narrow: No Aug"]] == "–"
    assert rows["drill"][col["Omni: No Aug"]] == "–"
    assert rows["**Average**"][col["Omni: No Aug"]] == "–"
    assert rows["drill"][col["Narrow: UB"]] == "–"
    assert rows["**Average**"][col["Narrow: UB"]].endswith("†")
    assert parse_cell(rows["drill"][col["Narrow: No Aug"]])[:3] == (0.0, 0.0, pytest.approx(wilson_pct(0, 10)[1], abs=0.06))
    assert parse_cell(rows["mug"][col["Narrow: OP-Gen [oracle]"]])[3:] == (7, 10)


def test_table1_collection_time(sweep):
    md = write_table_report(sweep, videos=0).read_text()
    header, rows = parse_table(md, "## Table I")
    col = {h: i for i, h in enumerate(header[1:])}
    t = rows["data collection time (s)"]
    # op_gen: mean of 100/20 and 140/20 s of robot time; UB: 5 s + the 600-view scan
    assert float(t[col["Narrow: OP-Gen (ours)"]]) == pytest.approx((5.0 + 7.0) / 2)
    assert float(t[col["Omni: UB"]]) == pytest.approx(5.0 + 600 / SCAN_VIEWS_PER_S, abs=0.05)
    assert t[col["Narrow: No Aug"]] == "–"  # no demo store in that run
    assert float(rows["demo stage, compute (s)"][col["Narrow: OP-Gen (ours)"]]) == pytest.approx(4.0)


def test_total_table(sweep):
    md = write_table_report(sweep, videos=0).read_text()
    _, rows = parse_table(md, "### Narrow and Omni together")
    assert parse_cell(rows["OP-Gen (ours)"][0])[3:] == (8 + 2 + 6 + 6, 20 + 15 + 10 + 10)
    assert rows["OP-Gen (ours)"][1:] == ["3", "2"]


def test_table2_variants(sweep):
    md = write_table_report(sweep, videos=0).read_text()
    header, rows = parse_table(md, "## Table II")
    assert list(rows) == ["OP-Gen (ours)", "w/o VRF", "MP only", "MP + VRF", "Linear"]
    # per run: the rollout-weighted mean distance; then mean ± sample std over runs (cm)
    d_mug = (10 * 0.005 + 10 * 0.007) / 20
    d_drill = (10 * 0.02 + 20 * 0.08) / 30
    d = np.array([d_mug, d_drill]) * 100
    assert rows["Linear"][0] == f"{d.mean():.2f} ± {d.std(ddof=1):.2f}"
    sr, lo, hi, k, n = parse_cell(rows["Linear"][1])
    assert (k, n) == (10 + 9 + 4 + 3, 50)
    assert (lo, hi) == pytest.approx(wilson_pct(26, 50), abs=0.06)
    assert parse_cell(rows["Linear"][2])[3:] == (14, 20) and parse_cell(rows["Linear"][3])[3:] == (12, 30)
    # op: every op_gen run of variant op, whatever its generator (three hull runs and the oracle one)
    op = [(3, 10, 2, 10, 0.02, 0.04), (5, 10, 0, 5, 0.01, 0.10), (6, 10, 6, 10, 0.03, 0.03), (7, 10, 6, 10, 0.05, 0.05)]
    k = sum(a + c for a, _, c, *_ in op)
    n = sum(b + dd for _, b, _, dd, *_ in op)
    assert parse_cell(rows["OP-Gen (ours)"][1])[3:] == (k, n)
    dist = np.array([(b * x + dd * y) / (b + dd) for _, b, _, dd, x, y in op]) * 100
    assert rows["OP-Gen (ours)"][0] == f"{dist.mean():.2f} ± {dist.std(ddof=1):.2f}"
    assert rows["w/o VRF"][:4] == ["–"] * 4 and rows["w/o VRF"][4:] == ["0", "0"]


def test_skipped_runs_listed_not_fatal(sweep):
    runs, skipped = scan_runs(sweep)
    reasons = dict(skipped)
    assert set(reasons) == {"corrupt", "too-many", "unfinished"}
    assert "unreadable" in reasons["corrupt"]
    assert "successes=11" in reasons["too-many"]
    assert "no eval/results.json" in reasons["unfinished"]
    assert len(runs) == 8
    md = write_table_report(sweep, videos=0).read_text()
    _, rows = parse_table(md, "## Skipped runs")
    assert set(rows) == {"corrupt", "too-many", "unfinished"}
    header, _ = parse_table(md, "## Table I")
    assert not any("SPARTN" in h for h in header)  # both SPARTN runs were skipped


def test_empty_folder(tmp_path):
    md = write_table_report(tmp_path, videos=0).read_text()
    assert "0 runs read, 0 skipped." in md
    _, rows = parse_table(md, "## Table II")
    assert all(r[:4] == ["–"] * 4 for r in rows.values())


def test_runs_linked_into_one_folder_are_found_once(tmp_path):
    """Runs of different sweeps symlinked into one folder aggregate; a cycle or a second link is harmless."""
    make_run(tmp_path / "sweep_a", "mug-op_gen", task="mug", method="op_gen", generator="hull", narrow=(3, 10))
    make_run(tmp_path / "sweep_b", "drill-op_gen", task="drill", method="op_gen", generator="hull", narrow=(4, 10))
    agg = tmp_path / "all"
    agg.mkdir()
    (agg / "mug-op_gen").symlink_to(tmp_path / "sweep_a" / "mug-op_gen", target_is_directory=True)
    (agg / "drill-op_gen").symlink_to(tmp_path / "sweep_b" / "drill-op_gen", target_is_directory=True)
    (agg / "drill-again").symlink_to(tmp_path / "sweep_b" / "drill-op_gen", target_is_directory=True)
    (agg / "loop").symlink_to(agg, target_is_directory=True)
    runs, skipped = scan_runs(agg)
    assert skipped == []
    assert sorted(r["results"]["task"] for r in runs) == ["drill", "mug"]
    _, rows = parse_table(write_table_report(agg, videos=0).read_text(), "## Table I")
    assert parse_cell(rows["mug"][0])[3:] == (3, 10) and parse_cell(rows["drill"][0])[3:] == (4, 10)


def test_generator_options_get_their_own_column(tmp_path):
    """The ladder's hull and hull_tex rungs (same method and generator) stay apart in Table I."""
    make_run(tmp_path, "hull", task="mug", method="op_gen", generator="hull", narrow=(2, 10), omni=(1, 10))
    d = make_run(tmp_path, "hull_tex", task="mug", method="op_gen", generator="hull", narrow=(5, 10), omni=(4, 10))
    res = json.loads((d / "eval" / "results.json").read_text())
    (d / "eval" / "results.json").write_text(json.dumps({**res, "generator_options": ["view_texture"]}))
    header, rows = parse_table(write_table_report(tmp_path, videos=0).read_text(), "## Table I")
    col = {h: i for i, h in enumerate(header[1:])}
    assert parse_cell(rows["mug"][col["Narrow: OP-Gen (ours)"]])[3:] == (2, 10)
    assert parse_cell(rows["mug"][col["Narrow: OP-Gen [hull+view_texture]"]])[3:] == (5, 10)
    assert parse_cell(rows["mug"][col["Omni: OP-Gen [hull+view_texture]"]])[3:] == (4, 10)


def test_runs_whose_configs_differ_are_not_pooled(tmp_path):
    """The ladder's ub, ub_crop and ub_turned share method and generator: Table I keeps them apart by
    the settings they differ in, while seeds of one setting (and what only the evaluation or the run
    folder changes) still pool; Table II does the same for a variant."""
    crop = "policy:\n  crop_size: {}\natg:\n  approach_rot_deg: {}\n"
    turn = "eval:\n  simulator: {}\n  seed: {}\n  success_radius: 0.01\nrun_dir: /x/{}\n"  # bookkeeping only
    for name, seed, c, t, k in (("ub-0", 0, 0, 0.0, 8), ("ub-1", 1, 0, 0.0, 6), ("ub_crop", 0, 58, 0.0, 3),
                                ("ub_turned", 0, 0, 15.0, 5)):
        make_run(tmp_path, name, task="mug", method="ub", generator="scan", seed=seed, narrow=(k, 10),
                 config=crop.format(c, t) + turn.format("gt" if seed else "nerf", seed, name))
    make_run(tmp_path, "drill-ub", task="drill", method="ub", generator="scan", narrow=(9, 10), config=crop.format(0, 0.0))
    for name, c, k in (("lin", 0, 4), ("lin_crop", 58, 1)):
        make_run(tmp_path, name, task="mug", method="op_gen", generator="hull", variant="linear", narrow=(k, 10),
                 omni=(k, 10), config=crop.format(c, 0.0))
    md = write_table_report(tmp_path, videos=0).read_text()
    header, rows = parse_table(md, "## Table I")
    col = {h: i for i, h in enumerate(header[1:])}
    plain = "Narrow: UB [atg.approach_rot_deg=0.0, policy.crop_size=0]"
    assert parse_cell(rows["mug"][col[plain]])[3:] == (14, 20)  # the two seeds pooled
    assert parse_cell(rows["drill"][col[plain]])[3:] == (9, 10)  # the same setting on another task
    assert parse_cell(rows["mug"][col["Narrow: UB [atg.approach_rot_deg=0.0, policy.crop_size=58]"]])[3:] == (3, 10)
    assert parse_cell(rows["mug"][col["Narrow: UB [atg.approach_rot_deg=15.0, policy.crop_size=0]"]])[3:] == (5, 10)
    assert len([h for h in header if h.startswith("Narrow")]) == 3
    _, rows2 = parse_table(md, "## Table II")
    assert parse_cell(rows2["Linear [policy.crop_size=0]"][3])[3:] == (4, 10)
    assert parse_cell(rows2["Linear [policy.crop_size=58]"][3])[3:] == (1, 10)
    assert "Linear" not in rows2 and rows2["MP only"][1] == "–"  # the paper's empty rows stay
    # a different success criterion is a different experiment
    make_run(tmp_path, "ub-loose", task="mug", method="ub", generator="scan", seed=2, narrow=(10, 10),
             config=crop.format(0, 0.0) + "eval:\n  success_radius: 0.02\n")
    header, _ = parse_table(write_table_report(tmp_path, videos=0).read_text(), "## Table I")
    assert any("eval.success_radius=0.02" in h for h in header)


def test_an_older_config_is_named_by_what_it_lacks(tmp_path):
    """A run made before options were added lacks their keys: it stays apart, its column is named by
    the settings every run holds plus a count of the keys it lacks, while two newer runs that differ
    in such a key are still told apart by its value."""
    new = "policy:\n  crop_size: {}\naugment:\n  close_radius: {}\n  densify_radius: 0.0\n"
    make_run(tmp_path, "old", task="mug", method="op_gen", generator="hull", narrow=(7, 100),
             config="policy:\n  crop_size: 58\natg:\n  arm_blend: 0.3\n")
    for name, r, k in (("new", 0.007, 1), ("new_close5", 0.005, 2)):
        make_run(tmp_path, name, task="mug", method="op_gen", generator="hull", narrow=(k, 100),
                 config=new.format(0, r))
    header, rows = parse_table(write_table_report(tmp_path, videos=0).read_text(), "## Table I")
    col = {h: i for i, h in enumerate(header[1:])}
    old = "Narrow: OP-Gen [augment.close_radius=<unset>, policy.crop_size=58, 1 key not in its config.yaml]"
    assert parse_cell(rows["mug"][col[old]])[3:] == (7, 100)
    for r, k in ((0.007, 1), (0.005, 2)):
        name = f"Narrow: OP-Gen [augment.close_radius={r}, policy.crop_size=0, 1 key not in its config.yaml]"
        assert parse_cell(rows["mug"][col[name]])[3:] == (k, 100)
    assert len([h for h in header if h.startswith("Narrow")]) == 3
