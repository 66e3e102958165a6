#!/usr/bin/env bash
# Session 7 on one GPU (the commands behind experiments/results/2026-12-15_*session7*):
#   bench    grouped training: the loop formulation (bf16, M = 1/2/4/8), vmap M = 1/8 in fp32 on the
#            same card, and the lone step's candidate fusions
#   run100k  one whole preset=paper run at the full 100k steps (demo -> report), in the background,
#            checkpoints every 10k steps (preset=paper's policy.checkpoint_every)
#   geom     opgen generate preset=paper generator=hull on the other five tasks (generation/metrics.json)
#   collect  the 100k run's small files into $OUT
set -uo pipefail
R=/tmp/r; mkdir -p "$R"
export PYTHONUNBUFFERED=1 XLA_PYTHON_CLIENT_PREALLOCATE=false
quiet() { grep -v -E "Warning|cuda_timer|Delay kernel"; }
case "$1" in
  bench)
    timeout 200 python3 -m opgen_jax.bench.policy_bench --group --group-sizes 1 2 4 8 --dtypes bfloat16 \
      --formulations loop vmap --steps 100 --out "$R/group_loop_bf16.json" 2>&1 | quiet | tee "$R/bench_loop.log"
    timeout 100 python3 -m opgen_jax.bench.policy_bench --group --group-sizes 1 8 --dtypes float32 --steps 100 \
      --out "$R/group_fp32.json" 2>&1 | quiet | tee "$R/bench_fp32.log"
    cp "$R"/*.json "$R"/*.log "${OUT:-$R}/" 2>/dev/null ;;
  variants)
    timeout 150 python3 -m opgen_jax.bench.policy_bench --variants base flat_opt spc500 --dtypes bfloat16 \
      --steps 100 --out "$R/variants_bf16.json" 2>&1 | quiet | tee "$R/bench_variants.log"
    cp "$R"/variants_bf16.json "$R"/bench_variants.log "${OUT:-$R}/" 2>/dev/null ;;
  run100k)
    setsid nohup bash -c "date -u +%s > $R/run100k.start; python3 -m opgen_jax.cli run preset=paper task=mug \
      method=op_gen policy.compute_dtype=bfloat16 run_dir=/tmp/runs/mug-op_gen-100k > $R/run100k.log 2>&1; \
      echo \"exit \$?\" >> $R/run100k.log; date -u +%s > $R/run100k.end" > /dev/null 2>&1 &
    echo "started" ;;
  poll)
    sleep "${2:-240}"; tail -c 2000 "$R/run100k.log" | tr '\r' '\n' | grep -v -E '^\s*$' | tail -4 ;;
  geom)
    for t in ${TASKS:-drill plane coffee_pot bin fryer}; do
      timeout 200 python3 -m opgen_jax.cli generate preset=paper task=$t method=op_gen generator=hull \
        run_dir=/tmp/runs/geom-paper-$t 2>&1 | quiet | tail -3
      mkdir -p "$OUT/geom-paper-$t/generation"
      cp /tmp/runs/geom-paper-$t/generation/metrics.json "$OUT/geom-paper-$t/generation/" 2>/dev/null
      cp /tmp/runs/geom-paper-$t/config.yaml "$OUT/geom-paper-$t/" 2>/dev/null
      python3 -c "import json,sys; m=json.load(open('/tmp/runs/geom-paper-$t/generation/metrics.json'))['training']; print('$t', {k: v for k, v in m.items() if not isinstance(v, (list, dict))})" 2>&1 | tail -1
    done ;;
  collect)
    d=/tmp/runs/mug-op_gen-100k; o="$OUT/mug-op_gen-100k"
    (cd "$d" && find . -type f \( -name '*.json' -o -name '*.yaml' -o -name '*.md' -o -name '*.txt' -o -name '*.html' \) \
      -size -2M -not -path './checkpoints/*' -not -path '*/checkpoints/*' | while read -r f; do
        mkdir -p "$o/$(dirname "$f")"; cp "$f" "$o/$f"; done)
    cp "$R"/run100k.* "$OUT/" 2>/dev/null
    tail -c 3000 "$R/run100k.log" | tr '\r' '\n' | grep -v -E '^\s*$' | tail -30 ;;
esac
