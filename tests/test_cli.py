"""The `opgen` console script through a real subprocess: outputs on disk, one-line errors, exit 2."""

import os
import subprocess
import sys

import pytest

from opgen_jax.demo import load_demo


def opgen(*args, cwd=None):
    env = dict(os.environ, JAX_PLATFORMS="cpu")
    return subprocess.run([sys.executable, "-m", "opgen_jax.cli", *args], capture_output=True, text=True,
                          env=env, cwd=cwd, timeout=300)


def test_demo_command_writes_demo_and_contact_sheet(tmp_path):
    run = tmp_path / "run"
    r = opgen("demo", "task=mug", f"run_dir={run}", "seed=1", "demo.image_size=32", "device=cpu")
    assert r.returncode == 0, r.stderr
    demo = load_demo(run / "demo" / "demo.zarr")
    assert demo.images.shape[1:] == (32, 32, 3) and demo.task == "mug"
    assert demo.masks[0].any()
    png = run / "demo" / "contact_sheet.png"
    assert png.stat().st_size > 1000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (run / "config.yaml").exists() and (run / "timings.json").exists()
    assert not [p for p in run.rglob(".*tmp*")]  # no temporary left behind


@pytest.mark.parametrize(
    "args, needle",
    [
        (("frobnicate",), "unknown command 'frobnicate'"),
        (("demo", "task=teapot"), "Could not find 'task/teapot'"),
        (("demo", "demo.fpss=3"), "demo.fpss"),
        (("demo", "seed=abc"), "could not be converted to Integer"),
        (("demo", "task=custom", "task.mesh=/nonexistent/mesh.obj"), "/nonexistent/mesh.obj"),
    ],
)
def test_user_errors_are_one_line_exit_2(args, needle, tmp_path):
    r = opgen(*args, f"run_dir={tmp_path / 'r'}")
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert needle in r.stderr
    assert "Traceback" not in r.stderr
    assert len([ln for ln in r.stderr.splitlines() if ln.startswith("opgen: error")]) == 1


@pytest.mark.parametrize("option, needle", [
    ("eval.physics.backend=bullet", "eval.physics.backend='bullet'"),
    ("eval.simulator=unity", "eval.simulator='unity'"),
    ("augment.renderer=nope", "augment.renderer 'nope'"),
])
def test_run_rejects_bad_options_before_any_stage(option, needle, tmp_path):
    run = tmp_path / "r"
    r = opgen("run", "preset=smoke", "device=cpu", option, f"run_dir={run}")
    assert r.returncode == 2 and needle in r.stderr, r.stderr[-2000:]
    assert "Traceback" not in r.stderr
    assert not (run / "demo").exists()  # no stage ran


def test_help_lists_commands():
    r = opgen("--help")
    assert r.returncode == 0 and "demo" in r.stdout and "--cfg job" in r.stdout
    for command in ("bench", "table"):  # the two commands that are no hydra application
        r = opgen(command, "--help")
        assert r.returncode == 0 and f"opgen {command}" in r.stdout, r.stderr


def test_sweep_with_joblib_launcher(tmp_path):
    sweep = tmp_path / "sweep"
    r = opgen("demo", "-m", "task=mug,bin", "demo.image_size=24", "demo.motion_seconds=2", "device=cpu",
              "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={sweep}")
    assert r.returncode == 0, r.stderr[-3000:]
    made = sorted(p.parent.parent.name for p in sweep.glob("*/demo/demo.zarr"))
    assert made == ["task=bin", "task=mug"]  # named by the swept option only
    for d in sweep.glob("*/demo/demo.zarr"):
        assert load_demo(d).images.shape[1:] == (24, 24, 3)


def test_sweep_with_many_fixed_options_names_jobs_by_the_swept_ones(tmp_path):
    # every option in the name would pass the 255-byte limit of a file name (an OSError from hydra)
    fixed = ["demo.image_size=24", "demo.motion_seconds=2", "device=cpu", "generator.n_queries=16",
             "generator.metric_rings=1", "generator.metric_per_ring=8", "nerf.n_steps=150", "mesh_resolution=48",
             "atg.num_trajectories=4", "atg.num_iters=40", "augment.num_points=96", "augment.render_batch=48",
             "policy.num_steps=40", "policy.eval_every=20", "policy.steps_per_call=20", "eval.n_starts=2",
             "eval.max_steps=8"]
    assert len(",".join(fixed)) > 255
    sweep = tmp_path / "sweep"
    r = opgen("demo", "-m", "task=mug,bin", "seed=0,1", *fixed, f"hydra.sweep.dir={sweep}")
    assert r.returncode == 0, r.stderr[-3000:]
    made = sorted(p.parent.parent.name for p in sweep.glob("*/demo/demo.zarr"))
    assert made == ["seed=0,task=bin", "seed=0,task=mug", "seed=1,task=bin", "seed=1,task=mug"]


def test_sweep_naming_falls_back_to_the_job_number_and_respects_the_user():
    from opgen_jax.cli import sweep_naming

    assert sweep_naming(["task=mug,bin", "seed=3"]) == [
        "hydra.job.config.override_dirname.exclude_keys=['run_dir','device','hydra.launcher.n_jobs','seed']"]
    assert sweep_naming(["generator.external.command=" + "x" * 220 + ",y"]) == ["hydra.sweep.subdir=${hydra.job.num}"]
    assert sweep_naming(["task=mug,bin", "hydra.sweep.subdir=${hydra.job.num}"]) == []


@pytest.mark.parametrize("args, needle", [
    (("demo", "-m", "task=mug,teapot"), "task/teapot"),  # one bad job stops the sweep before any work
    (("demo", "-m", "task=mug", "hydra/launcher=nope"), "unknown launcher 'nope'"),
])
def test_sweep_is_validated_at_start(tmp_path, args, needle):
    r = opgen(*args, f"hydra.sweep.dir={tmp_path / 's'}")
    assert r.returncode == 2 and needle in r.stderr
    assert not (tmp_path / "s").exists()


def test_train_on_a_given_dataset(tmp_path):
    import json

    import numpy as np

    from opgen_jax.augment.dataset import save_dataset

    rng = np.random.default_rng(0)
    K = 40
    pose = np.tile(np.array([1.0, 0, 0, 0, 0, 0, 0.2], np.float32), (K, 1))
    save_dataset(tmp_path / "d.zarr", img=rng.integers(0, 255, (K, 64, 64, 3), dtype=np.uint8),
                 action=rng.normal(size=(K, 4, 7)).astype(np.float32), eef_pose=pose, cam_pose=pose,
                 gripper=np.zeros(K, np.float32), episode_ends=np.array([20, 40]))
    run = tmp_path / "run"
    r = opgen("train", f"dataset={tmp_path / 'd.zarr'}", f"run_dir={run}", "preset=smoke", "device=cpu",
              "policy.num_steps=6", "policy.eval_every=3", "policy.steps_per_call=3")
    assert r.returncode == 0, r.stderr[-3000:]
    m = json.loads((run / "policy" / "metrics.json").read_text())
    assert len(m["train_loss"]) >= 2 and not (run / "demo").exists()  # no upstream stage ran


def test_main_allocates_gpu_memory_on_demand_unless_told(monkeypatch):
    from opgen_jax import cli

    monkeypatch.delenv("XLA_PYTHON_CLIENT_PREALLOCATE", raising=False)
    assert cli.main(["nonexistent-command"]) == 2  # a user error, after the setting
    assert os.environ["XLA_PYTHON_CLIENT_PREALLOCATE"] == "false"
    monkeypatch.setenv("XLA_PYTHON_CLIENT_PREALLOCATE", "true")
    cli.main(["nonexistent-command"])
    assert os.environ["XLA_PYTHON_CLIENT_PREALLOCATE"] == "true"


# --- config names people type (issue 20) ------------------------------------------------------

def test_every_generator_is_a_config_group_option():
    from opgen_jax.cli import CONFIG_DIR, compose_config
    from opgen_jax.generation import generator_names

    assert {p.stem for p in (CONFIG_DIR / "generator").glob("*.yaml")} == set(generator_names())
    for name in generator_names():
        cfg = compose_config(["preset=smoke", f"generator={name}"])
        assert cfg.generator.generator == name and cfg.method_spec.generator == name  # op_gen uses it
        assert compose_config(["preset=smoke", f"generator.generator={name}"]).method_spec.generator == name  # alias


def test_methods_are_one_config_each():
    from opgen_jax.cli import compose_config
    from opgen_jax.methods import method_names

    assert set(method_names()) == {"no_aug", "op_pcd", "spartn", "op_gen", "ub", "ggmp"}
    specs = {m: compose_config(["preset=smoke", f"method={m}", "generator=oracle"]).method_spec for m in method_names()}
    # paper Table I: which generator and renderer each method uses; only op_gen and ggmp follow generator=
    assert {m: (s.generator, s.renderer, s.policy) for m, s in specs.items()} == {
        "no_aug": (None, None, True), "op_pcd": ("pcd", "generator", True), "spartn": ("partial", "field", True),
        "op_gen": ("oracle", "field", True), "ub": ("scan", "field", True), "ggmp": ("oracle", None, False)}


def test_a_broken_method_spec_is_one_clear_error(tmp_path):
    r = opgen("demo", "method_spec.renderer=field", "method_spec.generator=null", f"run_dir={tmp_path / 'r'}")
    assert r.returncode == 2 and "needs a generator" in r.stderr and "Traceback" not in r.stderr


def test_num_points_is_one_number(tmp_path):
    from opgen_jax.cli import compose_config
    from opgen_jax.errors import ConfigError
    from opgen_jax.pipeline import Pipeline, RunDir

    a = compose_config(["preset=smoke", "device=cpu", "atg.num_points=123"])
    b = compose_config(["preset=smoke", "device=cpu", "augment.num_points=123"])
    assert (a.atg.num_points, a.augment.num_points) == (123, 123) == (b.atg.num_points, b.augment.num_points)
    keys = [Pipeline(c, RunDir(tmp_path / n), log=lambda _: None).keys for c, n in ((a, "a"), (b, "b"))]
    assert keys[0] == keys[1]  # the same K is the same stage, whichever key spelled it
    ref = compose_config(["preset=smoke", "device=cpu"])
    assert Pipeline(ref, RunDir(tmp_path / "c"), log=lambda _: None).keys["atg"] != keys[0]["atg"]
    with pytest.raises(ConfigError, match="given twice"):
        compose_config(["preset=smoke", "atg.num_points=5", "augment.num_points=6"])


def test_hydra_cfg_job_prints_the_composed_config():
    import yaml

    r = opgen("run", "--cfg", "job", "preset=smoke", "generator=oracle", "atg.num_points=77")
    assert r.returncode == 0, r.stderr[-2000:]
    cfg = yaml.safe_load(r.stdout)
    assert cfg["generator"]["generator"] == "oracle" and cfg["preset_name"] == "smoke"
    assert cfg["augment"]["num_points"] == 77 and cfg["method"] == "op_gen"
    r = opgen("run", "--cfg", "job", "--resolve", "-p", "method_spec")  # preset=auto resolved as a run would
    assert r.returncode == 0 and yaml.safe_load(r.stdout) == {"generator": "hull", "renderer": "field", "policy": True}, r.stderr[-2000:]


def test_hydra_help_and_info(tmp_path):
    r = opgen("run", "--help")
    from opgen_jax.generation import generator_names

    assert r.returncode == 0 and f"generator: {', '.join(generator_names())}" in r.stdout, r.stderr[-2000:]
    assert "method: ggmp, no_aug, op_gen, op_pcd, spartn, ub" in r.stdout and "opgen <command>" in r.stdout
    r = opgen("run", "--info", "preset=smoke")
    assert r.returncode == 0 and "Config search path" in r.stdout, r.stderr[-2000:]
    r = opgen("run", "--info", "defaults", "generator=scan")
    assert r.returncode == 0 and "generator/scan" in r.stdout, r.stderr[-2000:]
    assert not (tmp_path / "runs").exists()
    r = opgen("run", "--cfg", "job", "task=teapot")  # overrides are checked: one line, exit 2
    assert r.returncode == 2 and "task/teapot" in r.stderr and "Traceback" not in r.stderr
    r = opgen("demo", "-m", "--cfg", "job", "task=mug,bin")
    assert r.returncode == 2 and "-m and --cfg" in r.stderr and "Traceback" not in r.stderr
