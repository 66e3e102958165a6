"""The GPU machine's wheel list covers every runtime dependency, and the machine check finds a missing one."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments" / "gpu"))
import check_deps  # noqa: E402


def _lists() -> dict[str, set[str]]:
    out = subprocess.run(["bash", str(ROOT / "experiments/gpu/wheels.sh"), "--list"], capture_output=True,
                         text=True, check=True).stdout
    return {k: set(v.split()) for k, _, v in (line.partition(": ") for line in out.splitlines())}


def test_every_runtime_dependency_is_carried_present_or_optional():
    lists = _lists()
    known = lists["base"] | lists["extra"] | lists["device"] | lists["optional"]
    deps = check_deps.requirement_names(ROOT / "pyproject.toml")
    assert "zarr" in deps and "manifold3d" in deps  # the parse reads the real list
    assert not set(deps) - known, f"add these to experiments/gpu/wheels.sh: {sorted(set(deps) - known)}"
    assert lists["optional"] == set(check_deps.OPTIONAL)


def test_the_check_passes_here_and_names_what_is_missing(tmp_path, capsys):
    assert check_deps.main([]) == 0  # this environment installs every dependency
    fake = tmp_path / "pyproject.toml"
    fake.write_text('[project]\nname = "x"\ndependencies = ["numpy>=1", "no-such-dist-here>=2", "imageio-ffmpeg"]\n')
    assert check_deps.missing(["numpy", "no-such-dist-here", "scikit-image"]) == ["no-such-dist-here"]
    assert check_deps.main(["--pyproject", str(fake)]) == 1
    err = capsys.readouterr()
    assert "missing required dependencies: no-such-dist-here" in err.err
