#!/usr/bin/env bash
# The paper preset on `mug` on the GPU machine: op_gen against no_aug (issue 6's acceptance), then
# the report table. Resumable: every stage is cached in its run folder, so a call cut short by the
# device's 10-minute limit is continued by running this again on the same warm machine.
#
#   STEPS=30000 METHODS="op_gen no_aug" bash experiments/gpu/paper_mug.sh
#
# Env: RUNS (run folders; default /tmp/runs), OUT (where logs and the small outputs are copied;
# default /tmp/out), STEPS (policy steps; the paper preset's 100k do not fit one session's device
# time), LIMIT (seconds before a run is stopped, to stay inside one call), EXTRA (more overrides).
set -uo pipefail
RUNS=${RUNS:-/tmp/runs}
OUTD=${OUT:-/tmp/out}
LIMIT=${LIMIT:-540}
mkdir -p "$RUNS" "$OUTD"
export XLA_PYTHON_CLIENT_PREALLOCATE=false PYTHONUNBUFFERED=1
t_end=$(( $(date +%s) + LIMIT ))
for m in ${METHODS:-op_gen no_aug}; do
  left=$(( t_end - $(date +%s) ))
  if [ "$left" -le 20 ]; then echo "[paper_mug] out of time before $m"; break; fi
  if [ -f "$RUNS/mug-$m/eval/results.json" ] && [ -f "$RUNS/mug-$m/report/report.md" ]; then
    echo "[paper_mug] $m finished earlier"; continue
  fi
  echo "[paper_mug] $m: ${left} s left"
  timeout --signal=KILL "$left" python -m opgen_jax.cli run preset=${PRESET:-paper} task=mug method="$m" \
    policy.num_steps="${STEPS:-30000}" policy.compute_dtype=bfloat16 ${EXTRA:-} \
    run_dir="$RUNS/mug-$m" 2>&1 | tr '\r' '\n' | grep -v -E '^\s*$' | tail -n 400 >> "$OUTD/run-$m.log"
  echo "[paper_mug] $m exit ${PIPESTATUS[0]}"
done
python -m opgen_jax.cli table "$RUNS" >> "$RUNS/table.log" 2>&1 || true
# What comes back from the device is at most 8 files, 2 folders down (the GPU service's limit): the
# per-method summaries flat, everything else small in one archive (datasets, checkpoints stay).
for m in ${METHODS:-op_gen no_aug}; do
  for f in eval/results.json timings.json; do
    [ -f "$RUNS/mug-$m/$f" ] && cp "$RUNS/mug-$m/$f" "$OUTD/$m-$(basename "$f")"
  done
done
(cd "$RUNS" && find . \( -name '*.json' -o -name '*.md' -o -name '*.log' -o -name '*.png' -o -name '*.yaml' -o -name '*.mp4' \) \
   -size -8M -not -path '*/checkpoints/*' -not -path '*.zarr/*' -print0 | tar czf "$OUTD/small_outputs.tgz" --null -T -)
tail -n 30 "$OUTD"/run-*.log
