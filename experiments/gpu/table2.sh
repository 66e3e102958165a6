#!/usr/bin/env bash
# Several paper-preset runs at once on ONE GPU (a small policy leaves the card partly idle, so
# concurrent runs finish sooner in total than one after another). Each run is resumable through its
# stage cache: call again on the same warm machine to continue.
#
#   JOBS="mug-no_vrf:atg.variant=no_vrf drill-no_aug:task=drill,method=no_aug" STEPS=20000 bash experiments/gpu/table2.sh
#
# Env: JOBS (name:override[,override...] per run, the run folder is $RUNS/name; task=mug and
# method=op_gen unless the overrides name them; default: Table II's four ablations on mug), RUNS,
# OUT, STEPS, LIMIT (seconds before the runs are killed), EXTRA (overrides for every run),
# DRY=1 (print the commands only).
set -uo pipefail
RUNS=${RUNS:-/tmp/runs}
OUTD=${OUT:-/tmp/out}
LIMIT=${LIMIT:-540}
JOBS=${JOBS:-"mug-no_vrf:atg.variant=no_vrf mug-mp_only:atg.variant=mp_only mug-mp_vrf:atg.variant=mp_vrf mug-linear:atg.variant=linear"}
mkdir -p "$RUNS" "$OUTD"
export XLA_PYTHON_CLIENT_PREALLOCATE=false PYTHONUNBUFFERED=1
for job in $JOBS; do
  name=${job%%:*}; ovr=${job#*:}
  if [ -f "$RUNS/$name/report/report.md" ]; then echo "[table2] $name finished earlier"; continue; fi
  dflt=""
  [[ ",$ovr" == *",task="* ]] || dflt="task=mug"
  [[ ",$ovr" == *",method="* ]] || dflt="$dflt method=op_gen"
  cmd="python -m opgen_jax.cli run preset=paper $dflt policy.num_steps=${STEPS:-20000} policy.compute_dtype=bfloat16 policy.lr=3e-4 ${ovr//,/ } ${EXTRA:-} run_dir=$RUNS/$name"
  if [ -n "${DRY:-}" ]; then echo "$cmd"; continue; fi
  ( timeout --signal=KILL "$LIMIT" $cmd 2>&1 | tr '\r' '\n' | grep -v -E '^\s*$' | tail -n 300 >> "$OUTD/run-$name.log"
    echo "[table2] $name exit ${PIPESTATUS[0]}" >> "$OUTD/run-$name.log" ) &
done
wait
[ -n "${DRY:-}" ] && exit 0
python -m opgen_jax.cli table "$RUNS" > "$OUTD/table.log" 2>&1 || true
for job in $JOBS; do
  name=${job%%:*}
  for f in eval/results.json timings.json; do
    [ -f "$RUNS/$name/$f" ] && cp "$RUNS/$name/$f" "$OUTD/$name-$(basename "$f")"
  done
done
tail -n 4 "$OUTD"/run-*.log
