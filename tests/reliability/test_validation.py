"""Every option is checked before any stage runs: exit 2, one line naming the key and value, and
neither a fresh run folder nor a finished run's files are touched."""

import pytest

from opgen_jax.warp_init import cuda_device_count

from .conftest import SMALL, assert_one_line_error, opgen_in_process, snapshot

NO_GPU = cuda_device_count() == 0

# (override, what the one line must name)
BAD_OPTIONS = [
    ("policy.lr=-1", "policy.lr=-1.0"),
    ("policy.lr=0", "policy.lr=0.0"),
    ("policy.num_steps=0", "policy.num_steps"),
    ("eval.n_starts=0", "eval.n_starts=0"),
    ("eval.max_steps=-5", "eval.max_steps=-5"),
    ("device=tpu", "device='tpu'"),
    ("device=cuda:7", "device=cuda:7"),
    ("eval.device=gpu", "eval.device='gpu'"),
    ("atg.variant=foo", "atg.variant='foo'"),
    ("augment.num_points=-10", "augment.num_points=-10"),
    ("augment.oversample_fraction=1.5", "augment.oversample_fraction=1.5"),
    ("augment.renderer=nope", "augment.renderer 'nope'"),
    ("generator.generator=nope", "generator.generator='nope'"),
    ("generator=nope", "generator/nope"),  # the config group: hydra names the file and the options
    ("method=nope", "method/nope"),
    ("task=teapot", "task/teapot"),
    ("+polcy.lr=0.1", "polcy"),
    ("++polcy.lr=0.1", "polcy"),
    ("polcy.lr=0.1", "did you mean 'policy'"),
    ("+policy.lrr=1", "did you mean 'policy.lr'"),
    ("+eval.physics.bakend=mjx", "eval.physics.bakend"),
    ("nerf.lr=nan", "nerf.lr=nan"),
    ("atg.learning_rate=inf", "atg.learning_rate=inf"),
    ("atg.num_waypoints=1", "atg.num_waypoints=1"),
    ("sdf.voxel_size=0", "sdf.voxel_size=0.0"),
    ("eval.physics.timestep=-0.01", "eval.physics.timestep"),
    ("eval.physics.backend=bullet", "eval.physics.backend='bullet'"),
    ("eval.simulator=unity", "eval.simulator='unity'"),
    ("seed=-1", "seed=-1"),
    ("seed=abc", "seed"),
    ("task.scale=-1", "task.scale=-1.0"),
    ("demo.image_size=32", "demo.image_size=32"),
    ("dataset=/nonexistent/d.zarr", "dataset=/nonexistent/d.zarr"),
    ("demo=/nonexistent/my_demo.npz", "demo=/nonexistent/my_demo.npz"),
    ("task.mesh=/nonexistent/m.obj", "task.mesh"),
]


@pytest.mark.parametrize("option, needle", BAD_OPTIONS, ids=[o for o, _ in BAD_OPTIONS])
def test_bad_option_stops_before_the_run_folder_exists(capsys, tmp_path, option, needle):
    run = tmp_path / "run"
    rc, _, err = opgen_in_process(capsys, "run", *SMALL, option, f"run_dir={run}")
    assert_one_line_error(rc, err, needle)
    assert not run.exists()  # nothing was made: the check came before any stage and any write


@pytest.mark.parametrize("option, needle", BAD_OPTIONS[::4], ids=[o for o, _ in BAD_OPTIONS[::4]])
def test_bad_option_leaves_a_finished_run_as_it_was(capsys, finished_run, option, needle):
    before = snapshot(finished_run)
    rc, _, err = opgen_in_process(capsys, "augment", *SMALL, option, f"run_dir={finished_run}")
    assert_one_line_error(rc, err, needle)
    assert snapshot(finished_run) == before  # config.yaml included: it is written after the checks


@pytest.mark.skipif(not NO_GPU, reason="needs a machine without a CUDA GPU")
@pytest.mark.parametrize("option", ["device=cuda", "device=cuda:0", "eval.device=cuda"])
def test_cuda_without_a_gpu(capsys, tmp_path, option):
    rc, _, err = opgen_in_process(capsys, "run", *SMALL, option, f"run_dir={tmp_path / 'run'}")
    line = assert_one_line_error(rc, err, option.split("=")[0], "no usable CUDA GPU")
    assert "=cpu" in line  # says what to use instead
    assert not (tmp_path / "run").exists()


def test_task_custom_without_a_mesh(capsys, tmp_path):
    rc, _, err = opgen_in_process(capsys, "demo", "task=custom", "device=cpu", f"run_dir={tmp_path / 'run'}")
    assert_one_line_error(rc, err, "task.mesh")


def test_unknown_command(capsys):
    rc, _, err = opgen_in_process(capsys, "frobnicate")
    assert_one_line_error(rc, err, "frobnicate")


def test_a_sweep_is_validated_job_by_job_before_any_runs(capsys, tmp_path):
    rc, _, err = opgen_in_process(capsys, "demo", "-m", "policy.lr=0.001,-1", "device=cpu",
                                  f"hydra.sweep.dir={tmp_path / 's'}")
    assert_one_line_error(rc, err, "policy.lr=-1.0")
    assert not (tmp_path / "s").exists()


def test_good_overrides_still_compose():
    from opgen_jax.cli import compose_config
    from opgen_jax.validate import validate_config

    cfg = compose_config([*SMALL, "generator=pcd", "demo=/some/where.npz"])
    assert cfg.generator.generator == "pcd" and cfg.demo_file == "/some/where.npz"
    cfg.demo_file = None
    validate_config(cfg)  # the shipped presets pass their own checks
    for preset in ("smoke", "cpu", "paper"):
        validate_config(compose_config([f"preset={preset}", "device=cpu"]))
