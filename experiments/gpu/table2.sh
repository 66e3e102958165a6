#!/usr/bin/env bash
# Table II at the paper's scale (issue 16): the five ATG variants on TASKS, the same starts for all
# of them (one seed: the ATG starts and the evaluation's starts both come from it), evaluated in
# both visual simulators (eval.simulator=gt: the true mesh; nerf: a field fitted to the full GT
# scan, the paper's). Resumable: every stage is cached in its run folder; call again on the same
# warm machine to continue after the 10-minute limit (LIMIT stops the runs before it).
#
#   bash experiments/gpu/table2.sh                         # 5 variants x mug drill fryer x gt nerf, 50k steps
#   PRESET=smoke TASKS=mug VARIANTS="op mp_only" STEPS=20 DTYPE=float32 PAR=2 bash experiments/gpu/table2.sh  # CPU dry run
#
# What runs, in phases (each skipped where its outputs exist):
#   1. per task, `opgen augment` of the first variant: demo, generation, ATG, dataset;
#   2. the other variants start from a copy of that run folder (demo and generation are reused:
#      their cache keys do not depend on the variant), then every job runs `opgen run` with the
#      first simulator (training, evaluation, report), PAR at a time;
#   3. each further simulator: a copy of the finished run (the policy is reused; only the
#      simulator's field and the evaluation run), the first variant of a task first so that the
#      others reuse its simulator field.
# Results: $RUNS/<sim>/<task>-<variant>/ per run; $OUT/table-<sim>.log (`opgen table`),
# $OUT/atg_stats.md (the trajectory statistics of every variant), $OUT/<sim>-<run>-results.json.
#
# Env: TASKS (mug drill fryer), VARIANTS (op no_vrf mp_only mp_vrf linear), SIMS (gt nerf), STEPS
# (50000), PRESET (paper), DTYPE (policy.compute_dtype, bfloat16), PAR (runs at once, 5), RUNS (/tmp/runs), OUT (/tmp/out), LIMIT (seconds
# for the whole call, 540), EXTRA (overrides for every run), PYTHON (python), DRY=1 (print only).
#
# Legacy mode: JOBS="name:override[,override...] ..." runs exactly those jobs at once in $RUNS/name
# (task=mug method=op_gen unless named), one simulator, as before:
#   JOBS="mug-no_vrf:atg.variant=no_vrf drill-no_aug:task=drill,method=no_aug" STEPS=20000 bash experiments/gpu/table2.sh
set -uo pipefail
RUNS=${RUNS:-/tmp/runs}
OUTD=${OUT:-/tmp/out}
LIMIT=${LIMIT:-540}
PY=${PYTHON:-python}
mkdir -p "$RUNS" "$OUTD"
export XLA_PYTHON_CLIENT_PREALLOCATE=false PYTHONUNBUFFERED=1
t_end=$(( $(date +%s) + LIMIT ))
left() { echo $(( t_end - $(date +%s) )); }

if [ -n "${JOBS:-}" ]; then  # legacy mode
  for job in $JOBS; do
    name=${job%%:*}; ovr=${job#*:}
    if [ -f "$RUNS/$name/report/report.md" ]; then echo "[table2] $name finished earlier"; continue; fi
    dflt=""
    [[ ",$ovr" == *",task="* ]] || dflt="task=mug"
    [[ ",$ovr" == *",method="* ]] || dflt="$dflt method=op_gen"
    cmd="$PY -m opgen_jax.cli run preset=${PRESET:-paper} $dflt policy.num_steps=${STEPS:-20000} policy.compute_dtype=bfloat16 policy.lr=3e-4 ${ovr//,/ } ${EXTRA:-} run_dir=$RUNS/$name"
    if [ -n "${DRY:-}" ]; then echo "$cmd"; continue; fi
    ( timeout --signal=KILL "$LIMIT" $cmd 2>&1 | tr '\r' '\n' | grep -v -E '^\s*$' | tail -n 300 >> "$OUTD/run-$name.log"
      echo "[table2] $name exit ${PIPESTATUS[0]}" >> "$OUTD/run-$name.log" ) &
  done
  wait
  [ -n "${DRY:-}" ] && exit 0
  $PY -m opgen_jax.cli table "$RUNS" > "$OUTD/table.log" 2>&1 || true
  for job in $JOBS; do
    name=${job%%:*}
    for f in eval/results.json timings.json; do
      [ -f "$RUNS/$name/$f" ] && cp "$RUNS/$name/$f" "$OUTD/$name-$(basename "$f")"
    done
  done
  tail -n 4 "$OUTD"/run-*.log
  exit 0
fi

TASKS=${TASKS:-mug drill fryer}
VARIANTS=${VARIANTS:-op no_vrf mp_only mp_vrf linear}
SIMS=${SIMS:-gt nerf}
PAR=${PAR:-5}
read -r -a VS <<< "$VARIANTS"
read -r -a SS <<< "$SIMS"
V0=${VS[0]}; S0=${SS[0]}
# Every run: the same seed (the default) and so the same ATG and evaluation starts for all variants.
base_args() {  # task variant sim
  echo "preset=${PRESET:-paper} task=$1 method=op_gen atg.variant=$2 eval.simulator=$3 policy.num_steps=${STEPS:-50000} policy.compute_dtype=${DTYPE:-bfloat16} policy.lr=3e-4 ${EXTRA:-}"
}
launch() {  # cmd name dir: runs in the background with what is left of LIMIT, logs to $OUT
  local cmd=$1 name=$2 dir=$3 l
  l=$(left)
  if [ -n "${DRY:-}" ]; then echo "$cmd run_dir=$dir"; return; fi
  if [ "$l" -le 20 ]; then echo "[table2] out of time before $name"; return; fi
  ( timeout --signal=KILL "$l" $cmd run_dir="$dir" 2>&1 | tr '\r' '\n' | grep -v -E '^\s*$' | tail -n 300 >> "$OUTD/run-$name.log"
    echo "[table2] $name exit ${PIPESTATUS[0]}" >> "$OUTD/run-$name.log" ) &
}
throttle() { while [ "$(jobs -rp | wc -l)" -ge "$PAR" ]; do wait -n; done; }
seed_copy() {  # src dst [stage...]: a copy of a run folder without its evaluation, report and the stages named
  local src=$1 dst=$2 st; shift 2
  [ -d "$dst" ] && return
  [ -n "${DRY:-}" ] && { echo "cp -a $src $dst"; return; }
  cp -a "$src" "$dst" || return
  for st in eval report "$@"; do rm -rf "${dst:?}/$st" "$dst/.stages/$st.json" "$dst/.stages/$st.started.json"; done
}

# 1. demo, generation, ATG and dataset of the first variant, all tasks at once
mkdir -p "$RUNS/$S0"
for t in $TASKS; do
  d="$RUNS/$S0/$t-$V0"
  [ -e "$d/dataset/dataset.zarr" ] && [ -f "$d/.stages/dataset.json" ] && continue
  launch "$PY -m opgen_jax.cli augment $(base_args "$t" "$V0" "$S0")" "$S0-$t-$V0-augment" "$d"
done
wait
# 2. every variant with the first simulator: training, evaluation, report (copies first, before
#    the first variant's run starts writing its folder again)
for t in $TASKS; do
  for v in "${VS[@]:1}"; do
    # the variant's own stages go (atg, dataset, policy): no stale statistics in a copy
    [ -d "$RUNS/$S0/$t-$V0/generation" ] || [ -n "${DRY:-}" ] && seed_copy "$RUNS/$S0/$t-$V0" "$RUNS/$S0/$t-$v" atg dataset policy
  done
done
for t in $TASKS; do
  for v in "${VS[@]}"; do
    d="$RUNS/$S0/$t-$v"
    [ -f "$d/report/report.md" ] && continue
    throttle
    launch "$PY -m opgen_jax.cli run $(base_args "$t" "$v" "$S0")" "$S0-$t-$v" "$d"
  done
done
wait
# 3. the other simulators on copies of the finished runs (policy reused)
for s in "${SS[@]:1}"; do
  mkdir -p "$RUNS/$s"
  for first in 1 0; do  # the first variant of each task first: it fits the simulator's field
    for t in $TASKS; do
      for v in "${VS[@]}"; do
        if [ "$first" = 1 ] && [ "$v" != "$V0" ]; then continue; fi
        if [ "$first" = 0 ] && [ "$v" = "$V0" ]; then continue; fi
        src="$RUNS/$S0/$t-$v"; d="$RUNS/$s/$t-$v"
        [ -f "$d/report/report.md" ] && continue
        if [ ! -f "$src/eval/results.json" ] && [ -z "${DRY:-}" ]; then echo "[table2] $s: $t-$v waits for its $S0 run"; continue; fi
        seed_copy "$src" "$d"
        f="$RUNS/$s/$t-$V0"
        if [ "$v" != "$V0" ] && [ -f "$f/.stages/simfield.json" ] && [ ! -e "$d/sim" ] && [ -z "${DRY:-}" ]; then
          cp -a "$f/sim" "$d/sim" && cp -a "$f/.stages/simfield.json" "$d/.stages/simfield.json"
        fi
        throttle
        launch "$PY -m opgen_jax.cli run $(base_args "$t" "$v" "$s")" "$s-$t-$v" "$d"
      done
    done
    wait
  done
done
[ -n "${DRY:-}" ] && exit 0
for s in "${SS[@]}"; do
  $PY -m opgen_jax.cli table "$RUNS/$s" > "$OUTD/table-$s.log" 2>&1 || true
  [ -f "$RUNS/$s/report.md" ] && cp "$RUNS/$s/report.md" "$OUTD/table-$s.md"
  for d in "$RUNS/$s"/*/; do
    n=$(basename "$d")
    for e in eval eval_nerf; do  # eval/ = GT renderer, eval_nerf/ = the full-scan field
      [ -f "$d/$e/results.json" ] && cp "$d/$e/results.json" "$OUTD/$s-$n-results.json"
    done
  done
done
$PY -m opgen_jax.report.atg_stats "$RUNS/$S0" > "$OUTD/atg_stats.md" 2>&1 || true
for t in $TASKS; do for v in "${VS[@]}"; do
  [ -f "$RUNS/$S0/$t-$v/atg/stats.json" ] && cp "$RUNS/$S0/$t-$v/atg/stats.json" "$OUTD/atg-$t-$v-stats.json"
done; done
tail -n 3 "$OUTD"/run-*.log
