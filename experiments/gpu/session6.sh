#!/usr/bin/env bash
# Session 6 on one GPU (the commands behind experiments/results/2026-12-15_*): grouped-training
# benchmark rows (bf16 first), then one whole preset=paper run at the full 100k steps (demo ->
# report) in the background; `fp32` runs the float32 benchmark rows after it.
#   bash experiments/gpu/session6.sh bench-bf16 | run100k | fp32 | collect
set -uo pipefail
R=/tmp/r; mkdir -p "$R"
export PYTHONUNBUFFERED=1 XLA_PYTHON_CLIENT_PREALLOCATE=false
quiet() { grep -v -E "Warning|cuda_timer|Delay kernel"; }
case "$1" in
  bench-bf16)
    python3 -m opgen_jax.bench.policy_bench --group --group-sizes 1 2 4 8 --dtypes bfloat16 --steps 100 \
      --out "$R/policy_group_bf16.json" 2>&1 | quiet | tee "$R/bench_bf16.log" ;;
  fp32)
    python3 -m opgen_jax.bench.policy_bench --group --group-sizes 1 2 4 8 --dtypes float32 --steps 100 \
      --out "$R/policy_group_fp32.json" 2>&1 | quiet | tee "$R/bench_fp32.log" ;;
  run100k)
    # setsid: the run outlives this call; later calls wait on it
    setsid nohup bash -c "date -u +%s > $R/run100k.start; python3 -m opgen_jax.cli run preset=paper task=mug \
      method=op_gen policy.compute_dtype=bfloat16 run_dir=/tmp/runs/mug-op_gen-100k > $R/run100k.log 2>&1; \
      echo \"exit \$?\" >> $R/run100k.log; date -u +%s > $R/run100k.end" > /dev/null 2>&1 &
    echo "started" ;;
  collect)
    d=/tmp/runs/mug-op_gen-100k
    (cd /tmp/runs && tar czf "$R/mug-op_gen-100k.tgz" --exclude='*.zarr' --exclude='checkpoints' \
      --exclude='*.npz' --exclude='*.obj' --exclude='*.mp4' --exclude='*.png' --exclude='*.gif' \
      --exclude='demo' --exclude='sim' --exclude='*.msgpack' mug-op_gen-100k)
    tail -c 3000 "$R/run100k.log" | tr '\r' '\n' | grep -v -E '^\s*$' | tail -40 ;;
esac
