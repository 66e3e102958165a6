#!/usr/bin/env bash
# Packs the GPU machine's missing packages into fewer carry calls than the wheel parts do.
#
# The wheel parts (.dev/w1..wN, from experiments/gpu/wheels.sh, which runs this script after them) are zip
# archives, and warp-lang's ~300 MB warp.so deflates only to 115 MB. Here the wheels are installed
# into a site directory for the machine's Python 3.12 (pip --target with --python-version, no
# registry needed), pruned, and packed as one xz tar: warp.so alone packs to ~81 MB with xz.
# Pruned: warp-clang.so (warp's LLVM, used only to compile CPU kernels: the project's warp code runs
# on cuda:0 whenever warp sees a GPU, collision/_warp_sdf.py default_device), warp's examples and
# tests, MuJoCo's docs. The result is N equal parts in .dev/s1 .. .dev/sN, the last one holding
# install.sh. A part and the working tree must fit one 64 MiB carry, so N is the fewest parts for
# which a part stays under 60 MiB less the tracked tree (git ls-files: 14.7 MiB on 2026-12-21, when
# mujoco 4.2's site packed to 96 MiB and went as three parts); PARTS=N overrides it.
#
# Usage, from the project root, after the wheel parts exist:
#   bash experiments/gpu/pack-site.sh
# then, on the GPU machine, one call per part:
#   carry [".dev/s1"]: mkdir -p /tmp/wp && cp .dev/s1/* /tmp/wp/
#   carry [".dev/sk"]: cp .dev/sk/* /tmp/wp/                      (each middle part, in order)
#   carry [".dev/sN"]: cp .dev/sN/* /tmp/wp/ && bash /tmp/wp/install.sh && export PYTHONPATH=/tmp/site:$PWD && ...
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"
ls .dev/w*/part.* > /dev/null
PIP=${PIP:-.venv/bin/pip}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
mkdir "$tmp/whl"
cat .dev/w*/part.* | tar xf - -C "$tmp/whl"
"$PIP" install -q --no-index --no-deps --no-compile --target "$tmp/site" \
  --python-version 3.12 --implementation cp --abi cp312 --platform manylinux_2_28_x86_64 \
  --platform manylinux_2_27_x86_64 --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 \
  --platform manylinux_2_34_x86_64 \
  --only-binary=:all: "$tmp"/whl/*.whl
rm -rf "$tmp/site/warp/bin/warp-clang.so" "$tmp/site/warp/examples" "$tmp/site/warp/tests" \
  "$tmp/site/mujoco/doc" "$tmp/site/bin"
du -sh "$tmp/site"
tar cf - -C "$tmp" site | xz -6 -T"${THREADS:-2}" > "$tmp/site.tar.xz"
tree=$(git ls-files -z | xargs -0 stat -c %s | awk '{s += $1} END {print s}')
room=$(( 60 * 1048576 - tree ))
size=$(stat -c %s "$tmp/site.tar.xz")
parts=${PARTS:-$(( (size + room - 1) / room ))}
echo "site.tar.xz $(( size / 1048576 )) MiB, working tree $(( tree / 1048576 )) MiB: $parts parts"
(cd "$tmp" && sha256sum site.tar.xz | cut -d' ' -f1 > site.sha256 && split -n "$parts" -d site.tar.xz part.)
cat > "$tmp/install.sh" <<'EOF'
#!/usr/bin/env bash
# On the GPU machine, after every part has been copied to /tmp/wp: reassemble, verify, unpack.
set -euo pipefail
cd /tmp/wp
cat part.* > site.tar.xz
[ "$(sha256sum site.tar.xz | cut -d' ' -f1)" = "$(cat site.sha256)" ] || { echo "site parts incomplete: copy every part again"; exit 1; }
rm -rf /tmp/site
python3 -c "import tarfile; tarfile.open('site.tar.xz').extractall('/tmp')"
echo "unpacked /tmp/site: export PYTHONPATH=/tmp/site:\$PWD"
EOF
rm -rf .dev/s*
n=0
for p in "$tmp"/part.*; do n=$((n + 1)); mkdir -p ".dev/s$n"; mv "$p" ".dev/s$n/"; done
cp "$tmp/site.sha256" "$tmp/install.sh" ".dev/s$n/"
du -sh .dev/s*
echo "parts: $n"
