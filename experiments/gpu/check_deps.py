"""Which of the project's runtime dependencies (pyproject.toml) this Python lacks, by distribution.

On the GPU machine the wheels that it lacks are carried into /tmp/site (experiments/gpu/wheels.sh);
a dependency missing there stops a run only when the stage that imports it starts, minutes into a
short lease (2026-12-21: manifold3d, then zarr). `session8.sh all` runs this first and starts
nothing if a required one is missing.

    python experiments/gpu/check_deps.py [--pyproject pyproject.toml]   # exit 1 and the names if any is missing
"""

from __future__ import annotations

import argparse
import importlib.metadata as md
import importlib.util
import re
import sys
import tomllib
from pathlib import Path

OPTIONAL = {"imageio-ffmpeg": "rollout videos only (the report says they were not made); its wheel is ~30 MB"}
"""Dependencies a GPU session may go without, and what is lost."""


MODULES = {"opencv-python-headless": "cv2", "scikit-image": "skimage", "pillow": "PIL", "hydra-core": "hydra",
           "hydra-joblib-launcher": "hydra_plugins.hydra_joblib_launcher", "warp-lang": "warp",
           "mujoco-mjx": "mujoco.mjx", "orbax-checkpoint": "orbax.checkpoint", "imageio-ffmpeg": "imageio_ffmpeg"}
"""Import names of the distributions whose differ: a machine may have a module under another
distribution (OpenCV as opencv-python rather than the headless wheel), so a distribution not found
is looked up by its module too."""


def requirement_names(pyproject: Path) -> list[str]:
    deps = tomllib.loads(pyproject.read_text())["project"]["dependencies"]
    return [re.match(r"[A-Za-z0-9._-]+", d).group(0) for d in deps]


def missing(names: list[str]) -> list[str]:
    out = []
    for n in names:
        try:
            md.version(n)
        except md.PackageNotFoundError:
            try:
                found = importlib.util.find_spec(MODULES.get(n, n.replace("-", "_"))) is not None
            except ImportError:  # the parent of a dotted module is missing
                found = False
            if not found:
                out.append(n)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--pyproject", default=str(Path(__file__).resolve().parents[2] / "pyproject.toml"))
    a = p.parse_args(argv)
    gone = missing(requirement_names(Path(a.pyproject)))
    required = [n for n in gone if n not in OPTIONAL]
    for n in gone:
        print(f"missing: {n}" + (f" (optional: {OPTIONAL[n]})" if n in OPTIONAL else ""))
    if required:
        print(f"missing required dependencies: {' '.join(required)}; add them to experiments/gpu/wheels.sh "
              "and rebuild the wheel parts", file=sys.stderr)
        return 1
    print("dependencies: all present" + (" but the optional ones above" if gone else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
