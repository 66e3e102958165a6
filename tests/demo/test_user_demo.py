"""`opgen ... demo=<path>`: the pipeline runs on the user's own demonstration, recorded elsewhere."""

import json
import os
import subprocess
import sys

import jax
import numpy as np
import pytest

from opgen_jax.augment.dataset import load_dataset
from opgen_jax.demo import load_demo, save_demo, segment_object
from opgen_jax.world.demonstrator import DemoConfig, record_demo
from opgen_jax.world.tasks import get_task

ENV = dict(os.environ, JAX_PLATFORMS="cpu")
SMALL = ["preset=smoke", "device=cpu", "method=no_aug", "seed=0"]


def opgen(*args):
    return subprocess.run([sys.executable, "-m", "opgen_jax.cli", *args], capture_output=True, text=True, env=ENV,
                          timeout=1800)


def opgen_here(capsys, *args):
    """The same in this process (seconds of start-up saved)."""
    from opgen_jax.cli import main

    capsys.readouterr()
    rc = main(list(args))
    out, err = capsys.readouterr()
    return subprocess.CompletedProcess(args, rc, out, err)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A demo recorded with seed 7 and saved outside any run folder, as .npz and as .zarr."""
    demo = record_demo(jax.random.PRNGKey(7), get_task("mug"), DemoConfig(motion_seconds=3.0), device="cpu")
    where = tmp_path_factory.mktemp("my_recordings")
    return demo, save_demo(demo, where / "take1.npz"), save_demo(demo, where / "take1.zarr")


@pytest.mark.parametrize("fmt", ["npz", "zarr"])
def test_augment_runs_on_the_users_demo(recorded, tmp_path, capsys, fmt):
    demo, npz, zarr_path = recorded
    src = npz if fmt == "npz" else zarr_path
    run = tmp_path / "run"
    # the real CLI once (a subprocess), the rest in this process
    r = opgen("augment", *SMALL, f"demo={src}", f"run_dir={run}") if fmt == "npz" else \
        opgen_here(capsys, "augment", *SMALL, f"demo={src}", f"run_dir={run}")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "copied the user demonstration" in r.stdout
    copy = load_demo(run / "demo" / "demo.zarr")
    np.testing.assert_array_equal(copy.images, demo.images)
    np.testing.assert_array_equal(copy.eef_poses, demo.eef_poses)
    # the run's own seed would have recorded another demonstration
    scripted = record_demo(jax.random.PRNGKey(0), get_task("mug"), DemoConfig(motion_seconds=3.0), device="cpu")
    assert scripted.eef_poses.shape != demo.eef_poses.shape or not np.allclose(scripted.eef_poses, demo.eef_poses)
    origin = json.loads((run / "demo" / "origin.json").read_text())
    assert origin["source"] == str(src.resolve()) and origin["frames"] == demo.num_frames
    assert (run / "demo" / "contact_sheet.png").stat().st_size > 1000
    # no_aug's dataset is the demo's own motion phase: built from the user's frames
    ds = load_dataset(run / "dataset" / "dataset.zarr")
    b = demo.bottleneck_index + 1
    np.testing.assert_array_equal(ds.img, segment_object(demo.images[:b], demo.masks[:b]))
    np.testing.assert_allclose(ds.eef_pose, demo.eef_poses[:b])
    # again, without demo=: the user's demo is kept and every stage reused
    stat = (run / "demo" / "demo.zarr" / "data" / "img" / "0.0.0.0").stat()
    r = opgen_here(capsys, "augment", *SMALL, "augment.gripper_radius=0.02", f"run_dir={run}")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "using the user demonstration" in r.stdout and "[demo] running" not in r.stdout
    assert (run / "demo" / "demo.zarr" / "data" / "img" / "0.0.0.0").stat().st_mtime_ns == stat.st_mtime_ns


@pytest.mark.slow
def test_the_whole_pipeline_on_a_users_demo(recorded, tmp_path):
    """`opgen run demo=...` with OP-Gen, every stage at a tiny size (minutes on a CPU)."""
    _, npz, _ = recorded
    run = tmp_path / "run"
    r = opgen("run", "preset=smoke", "device=cpu", "method=op_gen", f"demo={npz}", f"run_dir={run}",
              "generator.n_queries=16", "generator.metric_rings=1", "generator.metric_per_ring=8", "nerf.n_steps=150",
              "mesh_resolution=48", "atg.num_trajectories=4", "atg.num_iters=40", "augment.num_points=96",
              "augment.render_batch=48", "policy.num_steps=20", "policy.eval_every=10", "policy.steps_per_call=10",
              "eval.n_starts=2", "eval.max_steps=8")
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads((run / "eval" / "results.json").read_text())
    assert res["method"] == "op_gen" and res["narrow"]["n"] == 2
    assert "copied the user demonstration" in r.stdout and "[demo] running" in r.stdout
