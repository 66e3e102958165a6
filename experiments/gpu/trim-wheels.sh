#!/usr/bin/env bash
# Re-packs the wheel parts under .dev/w1..wN (the GPU machine's missing wheels, a tar split into
# parts small enough to carry one per call, the last part holding install.sh) into parts of PART
# (default 56M: three parts),
# without the wheels that only MuJoCo's viewer uses (mujoco-studio, glfw, pyopengl: ~11 MB).
# The project's MuJoCo use (models, mj_step, mujoco.rollout, mjx) imports none of them: checked by
# running tests/evaluate/test_physics*.py and tests/world with those three imports blocked (102
# passed). A part and the working tree must fit one 64 MiB carry. Usage, from the project root:
#   PART=44M bash experiments/gpu/trim-wheels.sh
# then carry .dev/w1, .dev/w2, ... one per call, in order (install.sh is in the last one). Since
# 2026-12-21 the working tree is ~7.5 MiB, so a 56 MiB part no longer fits: use PART=44M (four parts).
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"
ls .dev/w*/part.* > /dev/null
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
mkdir "$tmp/whl"
cat .dev/w*/part.* | tar xf - -C "$tmp/whl"
install=$(ls .dev/w*/install.sh)
cp "$install" "$tmp/install.sh"
rm -f "$tmp"/whl/mujoco_studio-*.whl "$tmp"/whl/glfw-*.whl "$tmp"/whl/pyopengl-*.whl
(cd "$tmp/whl" && tar cf ../wheels.tar ./*.whl)
(cd "$tmp" && sha256sum wheels.tar | cut -d' ' -f1 > wheels.sha256 && split -b "${PART:-56M}" wheels.tar part.)
rm -rf .dev/w*
n=0
for p in "$tmp"/part.*; do n=$((n + 1)); mkdir -p ".dev/w$n"; mv "$p" ".dev/w$n/"; done
cp "$tmp/wheels.sha256" "$tmp/install.sh" ".dev/w$n/"
du -sh .dev/w*
echo "parts: $n"
