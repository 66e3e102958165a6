"""A non-editable install works outside the source tree: `opgen run preset=smoke`, `opgen bench --small`."""

import json
import os
import shutil
import site
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _build_isolation() -> list[str]:
    """`--no-build-isolation` where this interpreter can build the wheel itself (pyproject's
    build requirements: setuptools>=68 and wheel), else nothing: pip fetches them, as for a user."""
    try:
        import setuptools
        import wheel  # noqa: F401
    except ImportError:
        return []
    return ["--no-build-isolation"] if int(setuptools.__version__.split(".")[0]) >= 68 else []


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A fresh virtualenv holding `pip install --no-deps .` of this checkout (a wheel build, not
    editable), its dependencies borrowed from the running interpreter's site-packages.

    `venv --system-site-packages` made from inside a virtualenv would see the base interpreter's
    packages, not the virtualenv's; so the test's own site-packages is added by a .pth line
    instead. Such a line only extends sys.path (the .pth files there, among them an editable
    install's finder, are not run), so `opgen_jax` can come from nowhere but the new install.
    """
    tmp = tmp_path_factory.mktemp("install")
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    sp = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             check=True, capture_output=True, text=True).stdout.strip())
    # pip and setuptools too come from there (the build needs setuptools>=68, newer than ensurepip's)
    (sp / "_opgen_test_deps.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    src = tmp / "src"  # a copy, so the build leaves nothing (build/, *.egg-info) in the checkout
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".git", ".venv", "runs", "build", "*.egg-info",
                                                              "__pycache__", ".pytest_cache", "tests"))
    r = subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", *_build_isolation(), str(src)],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    shutil.rmtree(src)
    work = tmp / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(JAX_PLATFORMS="cpu", PYTHONUNBUFFERED="1")
    return venv, work, env


def test_installed_package_is_not_the_checkout(installed):
    venv, work, env = installed
    where = subprocess.run([str(venv / "bin" / "python"), "-c", "import opgen_jax; print(opgen_jax.__file__)"],
                           cwd=work, env=env, check=True, capture_output=True, text=True).stdout.strip()
    assert where.startswith(str(venv)) and (Path(where).parent / "configs" / "config.yaml").is_file(), where


@pytest.mark.slow
def test_installed_opgen_runs_the_smoke_preset(installed):
    venv, work, env = installed
    run = work / "run"
    r = subprocess.run([str(venv / "bin" / "opgen"), "run", "preset=smoke", "device=cpu", f"run_dir={run}"],
                       cwd=work, env=env, capture_output=True, text=True, timeout=3000)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    res = json.loads((run / "eval" / "results.json").read_text())
    assert res["method"] == "op_gen" and res["narrow"]["n"] > 0
    assert (run / "report" / "report.md").exists()


@pytest.mark.slow
def test_installed_opgen_bench_small(installed):
    venv, work, env = installed
    out = work / "bench.json"
    r = subprocess.run([str(venv / "bin" / "opgen"), "bench", "--small", f"--out={out}"],
                       cwd=work, env=env, capture_output=True, text=True, timeout=3000)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    res = json.loads(out.read_text())
    assert {"render", "nerf", "atg", "policy", "eval", "physics"} <= set(res)
