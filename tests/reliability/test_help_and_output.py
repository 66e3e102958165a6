"""`--help` of every plain-argument command, examples that work, quiet warp, progress, line-buffered logs."""

import os
import re
import subprocess
import sys

import numpy as np
import pytest

from opgen_jax.cli import COMMANDS, compose_config
from opgen_jax.validate import validate_config

from .conftest import SMALL, assert_one_line_error, opgen_in_process

ENV = dict(os.environ, JAX_PLATFORMS="cpu")


@pytest.mark.parametrize("command, needle", [("table", "opgen table <runs dir>"), ("bench", "--stage NAME")])
@pytest.mark.parametrize("flag", ["--help", "-h"])
def test_help_of_table_and_bench(capsys, tmp_path, monkeypatch, command, needle, flag):
    monkeypatch.chdir(tmp_path)
    rc, out, err = opgen_in_process(capsys, command, flag)
    assert rc == 0 and needle in out and "example:" in out
    assert not list(tmp_path.iterdir())  # `opgen table --help` made a folder `./--help/` before


@pytest.mark.parametrize("args, needles", [
    (("table",), ("needs a folder",)),
    (("table", "{file}"), ("{file}", "is a file")),
    (("table", "{missing}"), ("{missing}", "no such folder")),
    (("bench", "--bogus"), ("--bogus",)),
    (("bench", "--stage", "teleport", "--small"), ("teleport",)),
])
def test_table_and_bench_arguments(capsys, tmp_path, args, needles):
    f = tmp_path / "results.json"
    f.write_text("{}")
    sub = {"file": str(f), "missing": str(tmp_path / "nope")}
    rc, _, err = opgen_in_process(capsys, *[a.format(**sub) for a in args])
    assert_one_line_error(rc, err, *[n.format(**sub) for n in needles])
    assert f.read_text() == "{}" and not (tmp_path / "nope").exists()


def test_every_example_of_opgen_help_composes_and_validates(capsys, tmp_path):
    rc, out, _ = opgen_in_process(capsys, "--help")
    assert rc == 0
    examples = [ex for _, help_ in COMMANDS.values() for ex in re.findall(r"opgen (\w+)((?: [^\s:]+=\S+)+)", help_)]
    assert len(examples) >= 5
    for command, rest in examples:
        overrides = [o.replace("<dir>", str(tmp_path / "run")) for o in rest.split()]
        cfg = compose_config([*overrides, "device=cpu"])
        validate_config(cfg)
        assert command in COMMANDS


def test_warp_is_quiet_unless_asked(tmp_path):
    code = "from opgen_jax.warp_init import init_warp; init_warp(); import warp; warp.init()"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV)
    assert r.returncode == 0 and r.stdout + r.stderr == "", r.stdout + r.stderr
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env=dict(ENV, OPGEN_WARP_VERBOSE="1"))
    assert "Warp" in r.stdout + r.stderr


def test_a_cpu_command_prints_no_warp_lines_and_logs_line_by_line(run_copy):
    r = subprocess.run([sys.executable, "-m", "opgen_jax.cli", "augment", *SMALL, f"run_dir={run_copy}"],
                       capture_output=True, text=True, env=ENV, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    both = r.stdout + r.stderr
    assert "Warp " not in both and "CUDA driver" not in both
    assert "[dataset] reusing" in r.stdout
    code = "import sys; from opgen_jax.cli import main; main(['--help']); sys.stderr.write(str(sys.stdout.line_buffering))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV)
    assert r.stderr.strip().endswith("True")  # stdout is a pipe here, yet lines go out one by one


def test_rollouts_show_progress(capsys):
    import jax
    import jax.numpy as jnp

    from opgen_jax.evaluate.rollout import rollout
    from opgen_jax.evaluate.simulator import Simulator
    from opgen_jax.evaluate.starts import eval_starts
    from opgen_jax.geometry import Intrinsics
    from opgen_jax.world.task import default_T_eef_cam
    from opgen_jax.world.tasks import get_task

    task = get_task("mug")
    sim = Simulator.ground_truth(task.mesh, default_T_eef_cam(), Intrinsics.from_fov(70.0, 16, 16), device="cpu")

    def still(images, key):
        return jnp.zeros((images.shape[0], 4, 7))

    res = rollout(still, sim, eval_starts(task, 2, "omni", seed=0), jax.random.PRNGKey(0),
                  bottleneck=task.bottleneck, max_steps=8, progress="eval omni")
    err = capsys.readouterr().err
    assert "eval omni" in err and "/16 " in err  # over 2 rollouts x 8 steps
    assert np.all(~res.success)
