#!/usr/bin/env bash
# Builds the wheel parts for the GPU machine, every runtime dependency it lacks included, then packs
# them into the site parts (.dev/s1 .. .dev/sN; experiments/gpu/pack-site.sh says how they are carried).
#
# The machine has Python 3.12 with jax, flax, optax, orbax, numpy, scipy, scikit-image, OpenCV,
# matplotlib, pillow, tqdm and PyYAML. The workplace's wheel tool (device-wheels.sh, its path in
# DEVICE_WHEELS) brings the names in BASE; EXTRA are the project's other dependencies it does not,
# each with the packages it needs that the machine lacks. On 2026-12-21 a site without manifold3d and
# zarr cost two calls of a 30-minute lease: tests/test_gpu_wheels.py now fails when a dependency of
# pyproject.toml is in none of these lists, and experiments/gpu/check_deps.py checks the machine.
#
# Usage, from the project root, with the project's environment first on PATH:
#   PATH=$PWD/.venv/bin:$PATH bash experiments/gpu/wheels.sh
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"
BASE=(warp-lang mujoco mujoco-mjx trimesh hydra-core omegaconf jaxlie)
EXTRA=(manifold3d zarr numcodecs donfig google-crc32c typing-extensions hydra-joblib-launcher joblib)
DEVICE_HAS=(jax flax optax orbax-checkpoint numpy scipy scikit-image opencv-python-headless matplotlib pillow tqdm pyyaml)
OPTIONAL=(imageio-ffmpeg)  # rollout videos only (experiments/gpu/check_deps.py)
[ "${1:-}" = "--list" ] && { echo "base: ${BASE[*]}"; echo "extra: ${EXTRA[*]}"; echo "device: ${DEVICE_HAS[*]}"; echo "optional: ${OPTIONAL[*]}"; exit 0; }
bash "${DEVICE_WHEELS:-../shared/tools/device-wheels.sh}" "${EXTRA[@]}"
bash experiments/gpu/pack-site.sh
