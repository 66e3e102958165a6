"""End to end through the real CLI at smoke size: outputs, the stage cache, kill -9 and resume."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from opgen_jax.augment.dataset import load_dataset

# smoke preset, shrunk further so the CI suite stays short; every stage still runs for real
TINY = [
    "preset=smoke", "device=cpu", "seed=0",
    "demo.motion_seconds=3.0",
    "generator.n_queries=16", "generator.metric_rings=1", "generator.metric_per_ring=8",
    "nerf.n_steps=150",
    "mesh_resolution=48",
    "atg.num_trajectories=4", "atg.num_iters=40",
    "augment.num_points=96", "augment.render_batch=48",
    # the field itself (the smoke preset renders its mesh): the kill test needs a dataset stage
    # long enough to be caught mid-write, and the mesh renderer is checked against these images
    "augment.renderer=field",
    "policy.num_steps=40", "policy.eval_every=20", "policy.steps_per_call=20",
    "eval.n_starts=2", "eval.max_steps=8",
]
OUTPUTS = [
    "config.yaml", "timings.json", "demo/demo.zarr", "demo/contact_sheet.png", "generation/views.npz",
    "generation/metrics.json", "nerf", "mesh/object.obj", "atg/trajectories.npz", "atg/stats.json",
    "atg/trajectories.png", "dataset/dataset.zarr", "dataset/contact_sheet.png", "policy/metrics.json",
    "eval/results.json", "eval/rollouts.npz", "report/report.md",
]


def opgen_popen(run_dir, *extra):
    env = dict(os.environ, JAX_PLATFORMS="cpu", PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "opgen_jax.cli", "run", *TINY, f"run_dir={run_dir}", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)


def opgen_run(run_dir, *extra, timeout=1200):
    p = opgen_popen(run_dir, *extra)
    out, _ = p.communicate(timeout=timeout)
    assert p.returncode == 0, out[-4000:]
    return out


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    run = tmp_path_factory.mktemp("ref") / "run"
    t0 = time.perf_counter()
    out = opgen_run(run)
    return run, out, time.perf_counter() - t0


def test_run_writes_every_output(reference):
    run, out, _ = reference
    missing = [o for o in OUTPUTS if not (run / o).exists()]
    assert not missing, missing
    res = json.loads((run / "eval" / "results.json").read_text())
    for key in ("task", "method", "generator", "variant", "seed", "narrow", "omni", "timings"):
        assert key in res
    for which in ("narrow", "omni"):
        s = res[which]
        assert s["n"] == 2 and 0 <= s["successes"] <= 2
        for key in ("sr", "wci", "dist_mean", "collisions", "physical_successes"):
            assert key in s
        assert 0.0 <= s["wci"][0] <= s["sr"] <= s["wci"][1] <= 1.0
    ds = load_dataset(run / "dataset" / "dataset.zarr")
    assert ds.img.shape == (96, 64, 64, 3) and ds.action.shape == (96, 4, 7)
    assert "success [95% CI]" in out and "policy training" in out  # the final tables
    assert not list(run.rglob(".*tmp-*"))


def test_recorded_rollouts_are_the_evaluated_ones(reference):
    """eval/rollouts.npz holds the evaluation's own rollouts (not re-run ones), and the run report's
    videos are made of them."""
    from opgen_jax.report.video import read_video_frames
    from opgen_jax.rundir import open_run

    root, _, _ = reference
    run = open_run(root)
    rec = run.rollouts()
    for which in ("narrow", "omni"):
        per = run.results[which]["per_rollout"]
        r = rec[which]
        assert len(r["steps"]) == 2
        np.testing.assert_array_equal(r["steps"], per["steps"][:2])
        np.testing.assert_array_equal(r["success"], per["success"][:2])
        last = r["distance"][np.arange(2), r["steps"]]
        np.testing.assert_allclose(last, per["distance"][:2], rtol=1e-4, atol=1e-6)
        # the frames are the run's simulator's views of the recorded poses
        i, t = 0, int(r["steps"][0])
        np.testing.assert_array_equal(r["frames"][i, t], run.simulator.observe(r["poses"][i, t:t + 1]).images[0])
    videos = sorted((root / "report" / "videos").glob("*.mp4"))
    assert [v.name for v in videos] == [f"run_{w}_{i}.mp4" for w in ("narrow", "omni") for i in range(2)]
    assert len(read_video_frames(videos[0])) == int(rec["narrow"]["steps"][0]) + 1 + 10  # + 1 s held at 10 fps
    assert "## Rollout videos" in (root / "report" / "report.md").read_text()


def test_rerun_reuses_everything(reference):
    run, _, first = reference
    before = (run / "eval" / "results.json").read_text()
    t0 = time.perf_counter()
    out = opgen_run(run)
    again = time.perf_counter() - t0
    for stage in ("generate", "atg", "dataset", "policy", "eval"):
        assert f"[{stage}] reusing" in out, stage
    assert "running" not in out
    assert (run / "eval" / "results.json").read_text() == before
    assert again < 0.5 * first


def test_field_mesh_renderer_matches_the_field(reference):
    """The cpu/smoke presets' `augment.renderer=mesh` against the field's own renders (oracle)."""
    import trimesh

    from opgen_jax.demo import load_demo
    from opgen_jax.geometry import Cameras
    from opgen_jax.pipeline import field_mesh_renderer

    run, _, _ = reference
    ds = load_dataset(run / "dataset" / "dataset.zarr")
    intr = load_demo(run / "demo" / "demo.zarr").intrinsics
    mesh = trimesh.load(run / "mesh" / "object.obj", force="mesh", process=False)
    idx = np.linspace(0, len(ds.img) - 1, 16).round().astype(int)
    img = field_mesh_renderer(mesh, "cpu")(Cameras(poses=ds.cam_pose[idx].astype(np.float32), intrinsics=intr))
    ref = ds.img[idx].astype(np.float64)
    assert img.shape == ref.shape and img.dtype == np.uint8
    psnr = 10 * np.log10(255.0**2 / np.mean((img - ref) ** 2))
    # measured 30.5 dB on a cpu-preset mug field; this tiny, barely fitted field is blurrier
    assert psnr > 22.0, psnr
    # the object is where the field has it: masks agree on most object pixels
    m_mesh, m_field = img.max(-1) > 0, ref.max(-1) > 8
    iou = (m_mesh & m_field).sum() / max((m_mesh | m_field).sum(), 1)
    assert iou > 0.6, iou


def test_changed_option_reruns_only_what_depends_on_it(reference):
    run, _, _ = reference
    out = opgen_run(run, "eval.max_steps=6")
    for stage in ("generate", "atg", "dataset", "policy"):
        assert f"[{stage}] reusing" in out, stage
    assert "[eval] running" in out and "[policy] running" not in out
    opgen_run(run)  # back to the reference config for the tests below (eval reruns)


def test_changed_policy_option_trains_afresh(reference, tmp_path):
    """A finished policy of another config is not resumed (its checkpoints are cleared first)."""
    ref, _, _ = reference
    run = tmp_path / "run"
    shutil.copytree(ref, run)
    out = opgen_run(run, "policy.lr=0.0005")
    assert "[dataset] reusing" in out and "[policy] running" in out
    assert "[policy] cleared policy" in out
    m = json.loads((run / "policy" / "metrics.json").read_text())
    assert m["eval_steps"][-1] == 40 and json.loads((run / "policy" / "config.json").read_text())["policy"]["lr"] == 0.0005


def _kill_when(proc, run: Path, pattern: str, timeout=900):
    """SIGKILLs `proc` as soon as something matching `pattern` exists under `run` (as kill -9)."""
    t0 = time.time()
    while not list(run.glob(pattern)):
        if proc.poll() is not None:
            raise AssertionError(f"the run finished before {pattern} appeared")
        if time.time() - t0 > timeout:
            proc.kill()
            raise AssertionError(f"{pattern} never appeared")
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()


# during dataset writing its temporary store exists; during training a checkpoint has been saved.
# The killed run starts from a copy of the reference with that stage and those after it removed,
# so the expensive generation stage is not repeated.
DOWNSTREAM = {"dataset": ("dataset", "policy", "eval"), "policy": ("policy", "eval")}


@pytest.mark.parametrize("stage, pattern", [("dataset", "dataset/.dataset.zarr.tmp-*/data"),
                                            ("policy", "policy/checkpoints/*/*")])
def test_kill_and_resume_gives_the_same_result(reference, tmp_path, stage, pattern):
    ref, _, _ = reference
    run = tmp_path / "run"
    shutil.copytree(ref, run)
    for s in DOWNSTREAM[stage]:
        (run / ".stages" / f"{s}.json").unlink()
        shutil.rmtree(run / s)
    proc = opgen_popen(run)
    _kill_when(proc, run, pattern)
    assert not (run / ".stages" / f"{stage}.json").exists()
    out = opgen_run(run)
    assert "[atg] reusing" in out and f"[{stage}] running" in out
    a, b = load_dataset(ref / "dataset" / "dataset.zarr"), load_dataset(run / "dataset" / "dataset.zarr")
    np.testing.assert_array_equal(a.img, b.img)
    np.testing.assert_array_equal(a.action, b.action)
    ma = json.loads((ref / "policy" / "metrics.json").read_text())
    mb = json.loads((run / "policy" / "metrics.json").read_text())
    np.testing.assert_allclose(ma["val_loss"], mb["val_loss"], rtol=1e-5)
    ra = json.loads((ref / "eval" / "results.json").read_text())
    rb = json.loads((run / "eval" / "results.json").read_text())
    for which in ("narrow", "omni"):
        assert ra[which]["successes"] == rb[which]["successes"]
        np.testing.assert_allclose(ra[which]["dist_mean"], rb[which]["dist_mean"], rtol=1e-5)
    assert not list(run.rglob(".*tmp-*"))


def test_eval_in_the_full_scan_field_simulator(reference, tmp_path):
    """eval.simulator=nerf (the paper's simulator): fits a field to the GT scan, caches it, and
    evaluates in it; only the evaluation and that field are new."""
    ref, _, _ = reference
    run = tmp_path / "run"
    shutil.copytree(ref, run)
    gt_before = (run / "eval" / "results.json").read_text()
    out = opgen_run(run, "eval.simulator=nerf")
    for stage in ("generate", "atg", "dataset", "policy"):
        assert f"[{stage}] reusing" in out, stage
    assert "[simfield] running" in out and "[eval_nerf] running" in out
    # the field's evaluation stands beside the GT renderer's, which it leaves as it was
    res = json.loads((run / "eval_nerf" / "results.json").read_text())
    assert res["simulator"] == "nerf" and res["narrow"]["n"] == 2 and res["omni"]["n"] == 2
    assert (run / "eval_nerf" / "rollouts.npz").exists()
    assert (run / "eval" / "results.json").read_text() == gt_before
    assert json.loads(gt_before)["simulator"] == "gt"
    sim = json.loads((run / "sim" / "metrics.json").read_text())
    # a field of the true object's full scan reproduces the demo's own GT frames (the oracle)
    assert sim["psnr_demo_frames"] > 20.0, sim
    again = opgen_run(run, "eval.simulator=nerf")
    assert "[simfield] reusing" in again and "[eval_nerf] reusing" in again
    gt_again = opgen_run(run)
    assert "[eval] reusing" in gt_again
    # the run report shows both; the tables keep the simulators apart
    report = (run / "report" / "report.md").read_text()
    assert "visual simulator: ground-truth renderer" in report and "visual simulator: full-scan radiance field" in report
    from opgen_jax.report.report import write_table_report
    from opgen_jax.report.runs import scan_runs

    runs, _ = scan_runs(tmp_path)
    assert sorted((r["name"], r["simulator"]) for r in runs) == [("run", "gt"), ("run [nerf]", "nerf")]
    table = write_table_report(tmp_path, figures=False, videos=0).read_text()
    assert "## Table I: success from Narrow and Omni starts — simulator: full-scan radiance field" in table
    assert "## Table I: success from Narrow and Omni starts — simulator: ground-truth renderer" in table


def test_eval_in_the_training_renderer(reference, tmp_path):
    """eval.simulator=train (a diagnostic): the policy acts in the renderer that made its dataset,
    whose view of a dataset pose IS that pose's training image; its results stand beside the GT
    renderer's, which they leave as they were."""
    from opgen_jax.compose import compose_config
    from opgen_jax.demo.io import load_demo
    from opgen_jax.pipeline import Pipeline
    from opgen_jax.rundir import RunDir

    ref, _, _ = reference
    run = tmp_path / "run"
    shutil.copytree(ref, run)
    gt_before = (run / "eval" / "results.json").read_text()
    out = opgen_run(run, "eval.simulator=train")
    for stage in ("generate", "atg", "dataset", "policy"):
        assert f"[{stage}] reusing" in out, stage
    assert "[eval_train] running" in out and "[simfield]" not in out
    res = json.loads((run / "eval_train" / "results.json").read_text())
    assert res["simulator"] == "train" and res["narrow"]["n"] == 2
    assert (run / "eval" / "results.json").read_text() == gt_before
    assert "the policy's own training renderer" in (run / "report" / "report.md").read_text()
    # the oracle: the simulator's view of a dataset pose is that pose's training image
    cfg = compose_config([*TINY, f"run_dir={run}", "eval.simulator=train"])
    pipe = Pipeline(cfg, RunDir(run), log=lambda _: None)
    demo = load_demo(run / "demo" / "demo.zarr")
    sim = pipe.simulator(demo)
    ds = load_dataset(run / "dataset" / "dataset.zarr")
    idx = np.arange(0, len(ds.img), 12)
    seen = sim.observe(np.asarray(ds.eef_pose[idx], np.float64)).images
    diff = np.abs(seen.astype(np.int16) - np.asarray(ds.img[idx]).astype(np.int16))
    assert diff.mean() < 1.0 and np.percentile(diff, 99) <= 3, (diff.mean(), diff.max())
    # against the GT renderer's views of the same poses, which differ (the generated object)
    gt = Pipeline(compose_config([*TINY, f"run_dir={run}"]), RunDir(run), log=lambda _: None).simulator(demo)
    other = gt.observe(np.asarray(ds.eef_pose[idx], np.float64)).images
    assert np.abs(other.astype(np.int16) - np.asarray(ds.img[idx]).astype(np.int16)).mean() > 3 * diff.mean() + 1.0


def test_train_simulator_needs_a_dataset_renderer(tmp_path):
    p = subprocess.run([sys.executable, "-m", "opgen_jax.cli", "eval", *TINY, "method=no_aug", "eval.simulator=train",
                        f"run_dir={tmp_path / 'r'}"], capture_output=True, text=True,
                       env=dict(os.environ, JAX_PLATFORMS="cpu"), timeout=600)
    assert p.returncode == 2, p.stdout[-2000:] + p.stderr[-2000:]
    assert "eval.simulator=train" in p.stderr + p.stdout and "Traceback" not in p.stderr


def test_ggmp_reuses_generation_and_evaluates(reference, tmp_path):
    ref, _, _ = reference
    run = tmp_path / "run"
    shutil.copytree(ref, run)
    for s in ("atg", "dataset", "policy", "eval"):
        (run / ".stages" / f"{s}.json").unlink()
        shutil.rmtree(run / s)
    out = opgen_run(run, "method=ggmp")
    assert "[generate] reusing" in out and "[eval] running" in out
    assert "[policy] running" not in out and "[atg] running" not in out
    res = json.loads((run / "eval" / "results.json").read_text())
    assert res["method"] == "ggmp" and res["narrow"]["n"] == 2 and res["omni"]["n"] == 2


@pytest.mark.slow  # two processes compile the full-width smoke policy at once
def test_train_on_two_processes_through_the_cli(reference, tmp_path):
    """`opgen train` started twice with OPGEN_COORDINATOR/... (as srun or mpirun would): they train
    one policy over both processes' devices on the run's finished dataset; process 0 keeps the
    stage cache, and a rerun in one process reuses it."""
    import socket

    ref, _, _ = reference
    run = tmp_path / "run"
    shutil.copytree(ref, run)
    with socket.socket() as s:
        s.bind(("localhost", 0))
        port = s.getsockname()[1]
    procs = []
    for pid in range(2):
        env = dict(os.environ, JAX_PLATFORMS="cpu", PYTHONUNBUFFERED="1", OPGEN_COORDINATOR=f"localhost:{port}",
                   OPGEN_NUM_PROCESSES="2", OPGEN_PROCESS_ID=str(pid))
        procs.append(subprocess.Popen([sys.executable, "-m", "opgen_jax.cli", "train", *TINY, f"run_dir={run}",
                                       "policy.num_steps=20"], stdout=subprocess.PIPE,
                                      stderr=subprocess.STDOUT, text=True, env=env))
    outs = [p.communicate(timeout=1500)[0] for p in procs]
    for p, out in zip(procs, outs, strict=True):
        assert p.returncode == 0, out[-4000:]
    assert "[policy] running" in outs[0] and "wrote" in outs[0] and "wrote" not in outs[1]
    metrics = json.loads((run / "policy" / "metrics.json").read_text())
    assert metrics["num_devices"] == 2 and metrics["eval_steps"][-1] == 20
    out = subprocess.run([sys.executable, "-m", "opgen_jax.cli", "train", *TINY, f"run_dir={run}",
                          "policy.num_steps=20"], capture_output=True, text=True, timeout=600,
                         env=dict(os.environ, JAX_PLATFORMS="cpu")).stdout
    assert "[policy] reusing" in out
