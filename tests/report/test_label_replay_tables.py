"""The tables of experiments/diagnostics/label_replay.py: seeds averaged per task, never mixed up."""

import importlib.util
import json
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "experiments" / "diagnostics" / "label_replay.py"


@pytest.fixture(scope="module")
def lr():
    spec = importlib.util.spec_from_file_location("label_replay", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _out(task, narrow, omni, seed=None, overrides_seed=None, cone=30.0, n_traj=200, extra=()):
    extra = [*extra, *([f"atg.num_trajectories={n_traj}"] if n_traj != 200 else [])]
    config = {"overrides": ["preset=paper", f"task={task}", *extra]
              + ([f"seed={overrides_seed}"] if overrides_seed is not None else []),
              "task": task, "rot_weight_m": 0.02,
              "atg": {"approach_m": 0.03, "approach_cone_deg": cone, "approach_rot_deg": 0.0}}
    if seed is not None:
        config["seed"] = seed
    aug = {"gripper_radius": 0.01, "close_radius": 0.007, "densify_radius": 0.0, "densify_step": 0.001}
    # the planned count: a few starts may be dropped, which is not another row
    return {"config": config, "atg": {"num_trajectories": n_traj - 3},
            "labels": {"default": {"augment": aug, "stops": {"narrow": {"within": narrow}, "omni": {"within": omni}}}}}


def test_seeds_are_averaged_within_a_task_and_listed(lr):
    outs = [_out("mug", 0.80, 0.60),  # an old file: no seed recorded, none given -> seed 0
            _out("mug", 0.90, 0.70, overrides_seed=1),  # an old file with seed=1 among its overrides
            _out("mug", 0.90, 0.70, overrides_seed=1),  # the same replay again: not counted twice
            _out("mug", 0.70, 0.80, seed=2),
            _out("drill", 0.50, 0.40, seed=0)]
    assert [lr._seed(o) for o in outs] == [0, 1, 1, 2, 0]
    table = lr.summary(outs)
    row = next(line for line in table.splitlines() if line.startswith("| cone 30°"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[2] == "80 / 70 (3)"  # mug: (80 + 90 + 70) / 3, (60 + 70 + 80) / 3 over three seeds
    assert cells[3] == "50 / 40"  # drill: one seed, no count
    spread = lr.seed_spread(outs)
    assert "0: 80 / 60 · 1: 90 / 70 · 2: 70 / 80" in spread and "70–90 / 60–80" in spread
    assert "drill" not in spread  # one seed only: no spread row


def test_other_trajectory_counts_and_cones_are_other_rows(lr):
    outs = [_out("mug", 0.8, 0.6, seed=0), _out("mug", 0.6, 0.5, seed=0, n_traj=400),
            _out("mug", 0.5, 0.4, seed=0, cone=0.0),
            _out("mug", 0.4, 0.3, seed=0, extra=["atg.vrf_perturb_deg=10", "atg.approach_cone_deg=30"])]
    rows = [line for line in lr.summary(outs).splitlines() if line.startswith("| cone")]
    assert [r.split("|")[1].strip() for r in rows] == ["cone 30°", "cone 30°, 400 trajectories", "cone 0°",
                                                       "cone 30°, vrf_perturb_deg=10"]
    assert lr.seed_spread(outs) == ""


def test_replay_failures_counts_the_starts_every_file_fails(tmp_path, capsys):
    """replay_failures.py: the per-start failures across files, and the pooled azimuth bands cover
    every start once."""
    import numpy as np

    spec = importlib.util.spec_from_file_location("replay_failures", SCRIPT.parent / "replay_failures.py")
    rf = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(rf)
    n = 100
    a = np.zeros(n, bool)
    a[:50] = True
    b = a.copy()
    b[50:52] = True  # b closes two that a fails; starts 52-99 fail in both
    files = []
    for i, s in enumerate((a, b)):
        out = _out("drill", s.mean(), s.mean(), seed=i)  # drill: its centre is off the world's z axis
        out["labels"]["default"]["results"] = {"omni": {"per_rollout": {"success": s.tolist()}}}
        files.append(tmp_path / f"r{i}.json")
        files[-1].write_text(json.dumps(out))
    assert rf.main([str(f) for f in files]) == 0
    text = capsys.readouterr().out
    assert "fail in every file: 48 starts" in text
    assert "fail in all files but at most one: 50 starts; closed by each file: r0.json 0, r1.json 2" in text
    az = text.split("success by azimuth")[1].split("success by elevation")[0]
    counts = {int(line.split("[")[1].split(",")[0]): int(line.split("°")[1].split()[0]) for line in az.splitlines()[1:]}
    assert sum(counts.values()) == n
    # the bands are azimuths about the task's object centre, as the evaluation's starts are drawn
    from opgen_jax.compose import compose_config
    from opgen_jax.evaluate.starts import eval_starts, start_azimuths_deg
    from opgen_jax.rundir import load_task

    cfg = compose_config(["task=drill"])
    task = load_task(cfg)
    ref = start_azimuths_deg(eval_starts(task, n, "omni", cfg.eval.seed, half_width_deg=cfg.eval.narrow_half_width_deg,
                                         perturb_deg=cfg.eval.start_perturb_deg), task.object_center)
    assert counts == {lo: int(((ref >= lo) & (ref < lo + 60)).sum()) for lo in counts}
    # replays of two tasks are refused with one clear line
    other = json.loads(files[0].read_text())
    other["config"]["task"] = "mug"
    files[1].write_text(json.dumps(other))
    assert rf.main([str(f) for f in files]) == 2
    assert "several tasks" in capsys.readouterr().out


def test_a_diagnostic_centre_is_its_own_row(lr):
    true = _out("drill", 0.9, 0.9, seed=0)
    true["config"]["centre"] = "true"
    est = _out("drill", 0.8, 0.5, seed=0)
    est["config"]["centre"] = "estimate"  # the same row as a file written before the key existed
    rows = [line for line in lr.summary([_out("drill", 0.8, 0.5, seed=1), est, true]).splitlines()
            if line.startswith("| cone")]
    assert [[c.strip() for c in r.strip("|").split("|")][:3] for r in rows] == [
        ["cone 30°", "close < 0.7 cm", "80 / 50 (2)"], ["cone 30°, centre: true", "close < 0.7 cm", "90 / 90"]]


def test_lead_names_the_anchors_orientation(lr):
    """Files made before the option say nothing (the geodesic); the arm's anchors are named, from
    the record or from the override, and not for the variants without anchors."""
    old = _out("drill", 80, 50, seed=0)
    assert "anchors" not in lr._lead(old)[1]
    rec = _out("drill", 80, 50, seed=0)
    rec["config"]["atg"].update(anchor_orientation="arm", arm_base="auto")
    assert lr._lead(rec)[1].endswith("anchors: arm")
    given = _out("drill", 80, 50, seed=0, extra=["atg.anchor_orientation=arm"])
    given["config"]["atg"]["arm_base"] = "auto"
    assert lr._lead(given)[1] == "cone 30°, anchors: arm"
    mp = _out("drill", 80, 50, seed=0, extra=["atg.variant=mp_vrf"])
    mp["config"]["atg"].update(anchor_orientation="arm", arm_base="auto")
    assert "anchors" not in lr._lead(mp)[1]
    # the arm's rule before 2026-12-21 (files without atg.arm_base) is a row of its own, as is a fixed base
    before = _out("drill", 80, 50, seed=0)
    before["config"]["atg"]["anchor_orientation"] = "arm"
    assert lr._lead(before)[1] == "cone 30°, anchors: arm (arm: fixed base, blend)"
    mp_before = _out("drill", 80, 50, seed=0, extra=["atg.variant=mp_only"])
    assert lr._lead(mp_before)[1] == "cone 30° (arm: fixed base, blend), variant=mp_only"
    fixed = _out("drill", 80, 50, seed=0, extra=["atg.arm_base=fixed"])
    fixed["config"]["atg"].update(anchor_orientation="arm", arm_base="fixed")
    assert lr._lead(fixed)[1] == "cone 30°, anchors: arm, arm base fixed"


ROLL = Path(__file__).resolve().parents[2] / "experiments" / "diagnostics" / "roll_agreement.py"


def test_roll_agreement_on_two_straight_trajectories():
    """Two parallel straight approaches 5 mm apart, one rolled 10° about its path and turning 1° a
    step more: every pose's nearest other-trajectory pose is 5 mm away, 10° off in orientation (up
    to the turn accumulated since), and its next-step rotation differs by 1°; the poses' own angles
    to the bottleneck's orientation and step rotations are those of the two trajectories."""
    import numpy as np
    from scipy.spatial.transform import Rotation

    spec = importlib.util.spec_from_file_location("roll_agreement", ROLL)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    n = 60
    z = np.linspace(0.20, 0.0, n)  # from 20 cm above the bottleneck down to it
    poses = []
    for x, roll0, turn in ((0.0, 0.0, 0.0), (0.005, 10.0, 1.0)):
        for i in range(n):
            q = Rotation.from_euler("z", roll0 + turn * i, degrees=True).as_quat()  # xyzw
            poses.append([q[3], q[0], q[1], q[2], x, 0.0, z[i]])
    ends = np.array([n, 2 * n])
    b = np.array([1.0, 0, 0, 0, 0.0, 0.0, 0.0])
    out = mod.agreement(np.asarray(poses), ends, b, bands=((0.03, 0.08),))
    r = out["3-8 cm"]
    assert r["poses"] > 0
    assert r["neighbour_m"]["median"] == pytest.approx(0.005, abs=1e-6)
    assert r["step_rotation_diff_deg"]["median"] == pytest.approx(1.0, abs=1e-3)
    # trajectory 2 at step i is rolled 10 + i degrees: its distance band holds steps ~36-50
    assert 40.0 < r["orientation_deg"]["median"] < 65.0
    # each pose's own: trajectory 1 holds the bottleneck's orientation and never turns; trajectory
    # 2 is 46-60 deg from it in the band and turns 1 deg a step
    assert r["step_rotation_deg"]["p90"] == pytest.approx(1.0, abs=1e-3)
    assert r["step_rotation_deg"]["median"] < 1.0 + 1e-3
    assert 45.0 < r["to_goal_deg"]["p90"] < 61.0


def test_coverage_bands_and_counts_a_finished_rollout_once(lr):
    """`coverage`: two rollouts, 2 cm and 5 cm from the bottleneck, 1 and 3 mm from the poses they
    acted on; the first then stops and repeats its pose, which counts once."""
    import numpy as np

    def pose(z):
        return [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, z]

    b = pose(0.0)
    rec = [
        (np.array([pose(0.02), pose(0.05)]), np.array([0.001, 0.003]), np.radians([2.0, 6.0])),
        (np.array([pose(0.02), pose(0.04)]), np.array([0.001, 0.002]), np.radians([2.0, 4.0])),  # first repeats
        (np.array([pose(0.02), pose(0.005)]), np.array([0.001, 0.0005]), np.radians([2.0, 1.0])),
    ]
    cov = lr.coverage(rec, b)
    assert [cov[k]["poses"] for k in ("0-1 cm", "1-3 cm", "3-8 cm", "8-15 cm")] == [1, 1, 2, 0]
    assert cov["1-3 cm"]["position_cm"]["median"] == pytest.approx(0.1)
    assert cov["3-8 cm"]["position_cm"]["median"] == pytest.approx(0.25)
    assert cov["3-8 cm"]["angle_deg"]["median"] == pytest.approx(5.0)
    assert cov["0-1 cm"]["angle_deg"]["p90"] == pytest.approx(1.0)
    assert np.isnan(cov["8-15 cm"]["position_cm"]["median"])
