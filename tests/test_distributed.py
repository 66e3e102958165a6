"""Multi-process launch from the environment: what each launcher's variables mean, and the errors."""

import os
import subprocess
import sys

import pytest

from opgen_jax.distributed import initialize_from_env, launch_spec
from opgen_jax.errors import ConfigError

EXPLICIT = {"OPGEN_COORDINATOR": "node01:12355", "OPGEN_NUM_PROCESSES": "4", "OPGEN_PROCESS_ID": "2"}


def test_single_process_environments():
    assert launch_spec({}) is None
    assert launch_spec({"SLURM_STEP_NUM_TASKS": "1", "SLURM_PROCID": "0"}) is None
    # a batch script of a job with --ntasks=8 (not a step of 8 tasks) is one process
    assert launch_spec({"SLURM_NTASKS": "8", "SLURM_PROCID": "0"}) is None
    assert launch_spec({"SLURM_STEP_NUM_TASKS": "8"}) is None
    assert launch_spec({"OMPI_COMM_WORLD_SIZE": "1"}) is None
    assert launch_spec({**EXPLICIT, "OPGEN_NUM_PROCESSES": "1", "OPGEN_PROCESS_ID": "0"}) is None
    assert initialize_from_env({}) is False


def test_launchers():
    assert launch_spec(EXPLICIT) == {"method": "explicit", "coordinator_address": "node01:12355",
                                     "num_processes": 4, "process_id": 2}
    assert launch_spec({"SLURM_STEP_NUM_TASKS": "4", "SLURM_PROCID": "3"}) == {"method": "slurm"}
    assert launch_spec({"OMPI_COMM_WORLD_SIZE": "2"}) == {"method": "mpi"}
    # the explicit variables win over a scheduler's
    assert launch_spec({**EXPLICIT, "SLURM_STEP_NUM_TASKS": "4", "SLURM_PROCID": "3"})["method"] == "explicit"


@pytest.mark.parametrize("env, needle", [
    ({"OPGEN_COORDINATOR": "node01:12355"}, "OPGEN_NUM_PROCESSES, OPGEN_PROCESS_ID missing"),
    ({**EXPLICIT, "OPGEN_COORDINATOR": "node01"}, "expected host:port"),
    ({**EXPLICIT, "OPGEN_COORDINATOR": "node01:http"}, "expected host:port"),
    ({**EXPLICIT, "OPGEN_NUM_PROCESSES": "four"}, "must be integers"),
    ({**EXPLICIT, "OPGEN_PROCESS_ID": "4"}, "0 <= process id < processes"),
    ({**EXPLICIT, "OPGEN_PROCESS_ID": "-1"}, "0 <= process id < processes"),
])
def test_bad_explicit_variables(env, needle):
    with pytest.raises(ConfigError, match=needle):
        launch_spec(env)


def _opgen(*args, env_extra):
    env = dict(os.environ, JAX_PLATFORMS="cpu", **env_extra)
    return subprocess.run([sys.executable, "-m", "opgen_jax.cli", *args], capture_output=True, text=True,
                          env=env, timeout=300)


def test_cli_refuses_multi_process_where_it_does_not_apply(tmp_path):
    r = _opgen("demo", f"run_dir={tmp_path / 'd'}", env_extra=EXPLICIT)
    assert r.returncode == 2 and "only `opgen train` spreads over several" in r.stderr
    assert not (tmp_path / "d").exists()
    r = _opgen("train", env_extra=EXPLICIT)
    assert r.returncode == 2 and "needs run_dir=" in r.stderr
    r = _opgen("train", f"run_dir={tmp_path / 'empty'}", env_extra=EXPLICIT)
    assert r.returncode == 2 and "dataset stage is not done" in r.stderr and "opgen augment" in r.stderr
    r = _opgen("train", f"run_dir={tmp_path / 'g'}", "method=ggmp", env_extra=EXPLICIT)
    assert r.returncode == 2 and "trains no policy" in r.stderr
    r = _opgen("train", f"run_dir={tmp_path / 'e'}", env_extra={"OPGEN_COORDINATOR": "x:1"})
    assert r.returncode == 2 and "missing" in r.stderr
