#!/usr/bin/env bash
# The ladder of issue 15 on one GPU (docs/ladder.md): the rungs of `rung=` trained as one grouped
# sweep (policy.group=auto: ub, oracle, hull and hull_tex share one vmapped program; hull_jitter, a
# training option, is a group of its own), evaluated in the GT renderer, then the appearance-gap
# probe on the hull rungs and, as time allows, the full-scan field simulator.
#   bash experiments/gpu/session8.sh ladder        # background; poll with `poll`
#   bash experiments/gpu/session8.sh poll [secs]
#   bash experiments/gpu/session8.sh probe         # appearance gap of the hull rungs (GT views vs training views)
#   bash experiments/gpu/session8.sh nerf [rungs]  # eval.simulator=nerf for the named rungs (default: hull ub)
#   bash experiments/gpu/session8.sh train [rungs] # eval.simulator=train: each policy in its own dataset's renderer
#   bash experiments/gpu/session8.sh replay        # the labels' ceiling (label_replay.py) into the sweep folder
#   bash experiments/gpu/session8.sh collect       # small files into $OUT
#   bash experiments/gpu/session8.sh all [rungs]   # background: ladder, then the train and nerf evaluations of
#                                                  # [rungs] (default: every rung run), then the probe; poll, collect.
#                                                  # EVALS picks and orders the after-steps (default "train nerf probe";
#                                                  # "bench" there times the bench after the runs, into bench.tgz)
#   bash experiments/gpu/session8.sh bench         # issue 17's missing rows: M = 1, 2, 4 per dtype (SIZES, DTYPES;
#                                                  # VARIANTS for the lone step); needs only the machine's own
#                                                  # jax/flax: no wheels to carry; CONVS="lax matmul" also
#                                                  # times policy.conv_impl=matmul
# PAR=N runs the rungs' stages before training N at a time (hydra's joblib launcher: carry the joblib and
# hydra-joblib-launcher wheels too where the machine lacks them).
# STEPS (default 20000; the paper: 100k), TASK (default mug), RUNGS (default ub,oracle,hull,hull_tex),
# PRESET (default paper), DTYPE (bfloat16), EXTRA, TAG (the sweep folder's suffix: ladder-<task>-<TAG>; give
# the same TAG to the poll-free subcommands that read it); `collect` brings every ladder-* folder; a CPU dry run:
#   PRESET=smoke STEPS=20 DTYPE=float32 EXTRA="eval.n_starts=2" PYTHON=.venv/bin/python bash experiments/gpu/session8.sh ladder
set -uo pipefail
R=/tmp/r; mkdir -p "$R"
S=/tmp/runs/ladder-${TASK:-mug}${TAG:+-$TAG}  # TAG keeps a variant (e.g. EXTRA=augment.close_radius=0.005) apart
export PYTHONUNBUFFERED=1 XLA_PYTHON_CLIENT_PREALLOCATE=false
COMMON="preset=${PRESET:-paper} task=${TASK:-mug} policy.compute_dtype=${DTYPE:-bfloat16} policy.num_steps=${STEPS:-20000} ${EXTRA:-}"
case "$1" in
  ladder)
    rm -f "$R/ladder.end"
    # one rung alone is no sweep to hydra, whose folder would then be the job number: name it
    case "${RUNGS:-ub,oracle,hull,hull_tex}" in *,*) SUB="" ;; *) SUB="hydra.sweep.subdir='rung=${RUNGS}'" ;; esac
    setsid nohup bash -c "date -u +%s > $R/ladder.start; ${PYTHON:-python3} -m opgen_jax.cli run -m rung=${RUNGS:-ub,oracle,hull,hull_tex} \
      $COMMON policy.group=auto hydra.sweep.dir=$S ${SUB:+\"$SUB\"} ${PAR:+hydra/launcher=joblib hydra.launcher.n_jobs=$PAR} > $R/ladder.log 2>&1; echo \"exit \$?\" >> $R/ladder.log; \
      date -u +%s > ${END:-$R/ladder.end}" > /dev/null 2>&1 &
    echo "started: $S" ;;
  all)
    # one background chain, so that a short lease needs only this call, polls and the collect; nothing
    # starts while a required dependency is missing (2026-12-21: found minutes in, twice)
    ${PYTHON:-python3} experiments/gpu/check_deps.py || exit 1
    rm -f "$R/ladder.end"
    EVAL_RUNGS="${2:-$(echo "${RUNGS:-ub,oracle,hull,hull_tex}" | tr ',' ' ')}"
    rm -f "$R/sweep.end"
    setsid nohup bash -c "export BENCH_DIR=$R/bench; END=$R/sweep.end RUNGS='${RUNGS:-ub,oracle,hull,hull_tex}' bash $0 ladder; \
      while [ ! -f $R/sweep.end ]; do sleep 5; done; \
      for e in ${EVALS:-train nerf probe}; do echo \"== \$e\"; bash $0 \$e '$EVAL_RUNGS'; done >> $R/ladder.log 2>&1; \
      date -u +%s > $R/ladder.end" > /dev/null 2>&1 &
    echo "started: $S (then ${EVALS:-train nerf probe} of: $EVAL_RUNGS)" ;;
  poll)
    for _ in $(seq 1 $(( ${2:-240} / 5 ))); do [ -f "$R/ladder.end" ] && break; sleep 5; done
    tail -c 3000 "$R/ladder.log" | tr '\r' '\n' | grep -v -E '^\s*$|Warning|Delay kernel' | tail -6 ;;
  probe)
    for d in "$S"/rung=*; do  # the depth signal against each rung's appearance gap (no checkpoint needed)
      [ -d "$d/dataset" ] || continue
      mkdir -p "$d/report"
      timeout 120 ${PYTHON:-python3} -m opgen_jax.report.depth_signal "$d" --json "$d/report/depth_signal.json" --grid "$d/report/depth_signal.png" 2>&1 \
        | grep -v -E "Warning|Delay kernel|Warp|CUDA|Devices|Kernel|cache|Module|\"cuda|\"cpu" | tee "$d/report/depth_signal.txt" | tail -3
    done
    for d in "$S"/rung=hull*; do
      [ -d "$d/policy" ] || continue
      timeout 240 ${PYTHON:-python3} experiments/diagnostics/appearance_gap.py "$d" --grid "$d/report/appearance_gap.png" \
        2>&1 | grep -v -E "Warning|Delay kernel" | tee "$d/report/appearance_gap.txt" | tail -12
    done ;;
  nerf)
    for r in ${2:-hull ub}; do
      timeout 280 ${PYTHON:-python3} -m opgen_jax.cli eval rung=$r $COMMON eval.simulator=nerf "run_dir='$S/rung=$r'" 2>&1 \
        | tr '\r' '\n' | grep -E "^\| |done in" | tail -4
    done ;;
  replay)
    # the ceiling the labels set for this task and preset (docs/stops.md): a perfect memoriser of
    # the dataset, beside the trained rungs' stops; no checkpoint needed
    mkdir -p "$S"
    timeout 300 ${PYTHON:-python3} experiments/diagnostics/label_replay.py preset=${PRESET:-paper} task=${TASK:-mug} ${EXTRA:-} \
      --labels default --json "$S/label_replay.json" --md "$S/label_replay.md" 2>&1 | tr "\r" "\n" | grep -E "^\[replay\]" ;;
  train)
    for r in ${2:-hull ub}; do
      timeout 280 ${PYTHON:-python3} -m opgen_jax.cli eval rung=$r $COMMON eval.simulator=train "run_dir='$S/rung=$r'" 2>&1 \
        | tr '\r' '\n' | grep -E "^\| |done in" | tail -4
    done ;;
  bench)
    # one process per dtype, group sizes ascending: the device's peak memory is the process's running
    # maximum, so each row's peak is then its own. Session 10 measured M = 1 and 8 (H200); the default
    # fills in M = 2 and 4. VARIANTS="base flat_opt spc500" also times the lone step's candidates.
    # A CPU dry run: BENCH_ARGS="--small --steps 5" JAX_PLATFORMS=cpu PYTHON=.venv/bin/python OUT=/tmp/o
    # BENCH_DIR (default $OUT/bench): `all` sets it to $R/bench, which outlives the call, and `collect` packs it
    B="${BENCH_DIR:-$OUT/bench}"
    mkdir -p "$B"; nvidia-smi -L > "$B/card.txt" 2>&1 || true; date -u > "$B/date.txt"
    # CONVS="lax matmul": the convolutions' two forms (policy.conv_impl), one process each. The matmul
    # form's processes run under MATMUL_XLA_FLAGS (default: XLA's Triton GEMM fusion off): with it on,
    # the bf16 grouped step aborted while compiling on an H200 on 2026-12-21 (triton_tiling_propagation
    # "Check failed: subdim_size_accumulator == dim_size (64 vs. 15)",
    # experiments/results/2026-12-21_h200_bench_matmul_abort/); MATMUL_XLA_FLAGS= (empty) tries it as is.
    # Each row and variant is kept in its --out file as soon as it is measured, so a timeout loses
    # only the one being measured; a variant takes about 40-60 s (compile included) on an H100/H200.
    MX="${MATMUL_XLA_FLAGS---xla_gpu_enable_triton_gemm=false}"
    bench() {  # bench <file stem> <XLA_FLAGS> <time limit> <benchmark args...>: $B/<stem>.{json,log,flags}
      local f=$1 xf=$2 t=$3; shift 3
      echo "XLA_FLAGS=$xf" > "$B/$f.flags"
      XLA_FLAGS="$xf" timeout "$t" ${PYTHON:-python3} -m opgen_jax.bench.policy_bench "$@" --repeats 2 ${BENCH_ARGS:-} \
        --out "$B/$f.json" 2>&1 | grep -v -E "Warn|absl|Delay kernel|^    @" | tee "$B/$f.log" | tail -12
    }
    for cv in ${CONVS:-lax}; do for dt in ${DTYPES:-float32 bfloat16}; do
      if [ "$cv" = lax ]; then f="group_$dt" xf="${XLA_FLAGS:-}"; else f="group_${dt}_$cv" xf="$MX"; fi
      bench "$f" "$xf" ${T1:-150} --group --group-sizes ${SIZES:-1 2 4} --dtypes "$dt" --conv-impl "$cv"
    done; done
    V=" ${VARIANTS:-} "; V="${V/ matmul / }"
    [ -n "${V// /}" ] && bench variants "${XLA_FLAGS:-}" ${T2:-180} --variants $V
    # the matmul variant in a process of its own, under MATMUL_XLA_FLAGS
    case " ${VARIANTS:-} " in *" matmul "*) bench variants_matmul "$MX" ${T3:-90} --variants matmul ;; esac ;;
  collect)
    # each evaluation's rollouts without their frames (poses, distances, steps, outcomes: ~100 kB
    # where the frames are ~100 MB), so that the stops can be studied off the machine
    for f in /tmp/runs/ladder-*/rung=*/eval*/rollouts.npz; do  # every task and TAG of the session
      [ -f "$f" ] && ${PYTHON:-python3} -c "import numpy as np, sys; z = np.load(sys.argv[1]); \
np.savez_compressed(sys.argv[2], **{k: z[k] for k in z.files if not k.endswith('/frames')})" "$f" "${f%.npz}_poses.npz"
    done
    (cd /tmp/runs && find ladder-* -type f \( -name '*.json' -o -name '*.yaml' -o -name '*.md' -o -name 'rollouts_poses.npz' \
      -o -name '*.txt' -o -name 'appearance_gap.png' -o -name 'depth_signal.png' -o -name 'stops*.png' \) -size -2M -not -path '*checkpoints*' \
      -not -path '*/.stages/*' | tar czf "$OUT/ladder.tgz" -T -)
    [ -d "$R/bench" ] && tar czf "$OUT/bench.tgz" -C "$R" bench
    tr '\r' '\n' < "$R/ladder.log" | grep -v -E "it/s\]|step/s\]|^\s*$|Warning|Delay kernel" | tail -60 > "$OUT/ladder.log"
    ls -la "$OUT" ;;
esac
