"""Shared fixtures of the reliability suite: one user demonstration and one finished smoke run.

The finished run (`opgen augment method=no_aug demo=<user demo>`: demo copied in, dataset
rendered) is built once per session and never modified: tests that damage a run work on a copy
(`run_copy`), tests that must leave it untouched compare `snapshot`s before and after.
"""

import hashlib
import shutil
from pathlib import Path

import pytest

from opgen_jax.cli import main

# smallest settings that still run every stage of `opgen augment` for real
SMALL = ["preset=smoke", "device=cpu", "method=no_aug", "demo.motion_seconds=3.0"]


def snapshot(root: Path) -> dict[str, str]:
    """{relative path: sha256} of every file of a run folder (the lock file aside: it names the
    last holder, not the run's data)."""
    out = {}
    for f in sorted(Path(root).rglob("*")):
        if f.is_file() and f.name != ".lock":
            out[f.relative_to(root).as_posix()] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out


def opgen_in_process(capsys, *args) -> tuple[int, str, str]:
    """`opgen <args>` in this process: (exit status, stdout, stderr). An unmapped exception (a
    traceback in the real CLI) propagates and fails the test."""
    capsys.readouterr()
    rc = main(list(args))
    out, err = capsys.readouterr()
    return rc, out, err


def assert_one_line_error(rc: int, err: str, *needles: str) -> str:
    """Exit 2, exactly one `opgen: error:` line naming every needle, no traceback."""
    assert rc == 2, (rc, err[-2000:])
    lines = [ln for ln in err.splitlines() if ln.startswith("opgen: error:")]
    assert len(lines) == 1, err[-2000:]
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


@pytest.fixture(scope="session")
def user_demo(tmp_path_factory) -> Path:
    """A scripted demonstration recorded with seed 7 (the runs use seed 0), saved outside any run."""
    import jax

    from opgen_jax.demo import save_demo
    from opgen_jax.world.demonstrator import DemoConfig, record_demo
    from opgen_jax.world.tasks import get_task

    demo = record_demo(jax.random.PRNGKey(7), get_task("mug"), DemoConfig(motion_seconds=3.0), device="cpu")
    return save_demo(demo, tmp_path_factory.mktemp("elsewhere") / "my_demo.npz")


@pytest.fixture(scope="session")
def finished_run(tmp_path_factory, user_demo) -> Path:
    run = tmp_path_factory.mktemp("finished") / "run"
    rc = main(["augment", *SMALL, f"demo={user_demo}", f"run_dir={run}"])
    assert rc == 0
    assert (run / "dataset" / "dataset.zarr").is_dir() and (run / "demo" / "origin.json").is_file()
    return run


@pytest.fixture
def run_copy(finished_run, tmp_path) -> Path:
    """A private copy of the finished run, free to damage."""
    dst = tmp_path / "run"
    shutil.copytree(finished_run, dst)
    return dst
