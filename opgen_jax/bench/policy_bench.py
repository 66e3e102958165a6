"""Benchmark of the diffusion policy: training steps/s, DDIM inference latency and grouped
training (M models in one vmapped step: aggregate model-steps/s and device memory), warm-up excluded.

Usage: python -m opgen_jax.bench.policy_bench [--small] [--steps N] [--batch-sizes 64 256]
       python -m opgen_jax.bench.policy_bench --group [--small] [--group-sizes 1 2 4 8]
           [--dtypes bfloat16 float32] [--formulations vmap loop] [--out policy_group.json]
       python -m opgen_jax.bench.policy_bench --variants [base flat_opt spc500 matmul mu_bf16 no_ema] [--dtypes bfloat16]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import time
from pathlib import Path

import jax
import numpy as np

from opgen_jax.io import atomic_path
from opgen_jax.policy import Policy, PolicyConfig
from opgen_jax.policy.group import GroupTrainer, stack_data
from opgen_jax.policy.trainer import Trainer, make_optimizer

SMALL = dict(resnet_width=8, down_dims=(32, 64), diffusion_step_embed_dim=32)


def _time_runs(run, state, data, n: int, repeats: int):
    """Median wall seconds of `run(state, data, n)` (a trainer's fused steps) over `repeats` calls
    after one warm-up call (compilation); returns (seconds, the last state, its losses)."""
    state, losses = run(state, data, n)
    jax.block_until_ready(losses)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        state, losses = run(state, data, n)
        jax.block_until_ready(losses)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), state, losses


def bench_policy(batch_sizes=(64, 256), steps: int = 100, device=None, cfg: PolicyConfig | None = None,
                 repeats: int = 3, num_points: int = 2048, infer_batches=(1, 256)) -> dict:
    """Times training and inference of the policy on synthetic data held on the device.

    Args:
      batch_sizes: global training batch sizes to time.
      steps: training steps per timed call (one fused lax.scan); the first call (compile) is excluded.
      device: a jax device (default: all local devices, data parallel).
      cfg: policy config (default: the paper's sizes).
      repeats: timed calls; the median is reported.
      num_points: synthetic dataset size K.
      infer_batches: image batch sizes for the DDIM latency.

    Returns:
      {"device", "num_devices", "config", "train": {B: {"steps_per_s", "projected_100k_min"}},
       "infer_ms": {B: median ms for one `act` call}}.
    """
    cfg = cfg or PolicyConfig()
    devices = [device] if device is not None else jax.local_devices()
    rng = np.random.default_rng(0)
    s = cfg.image_size
    img = rng.integers(0, 256, (num_points, s, s, 3), dtype=np.uint8)
    act = rng.uniform(-1, 1, (num_points, cfg.pred_horizon, cfg.action_dim)).astype(np.float32)
    out = {"device": devices[0].device_kind, "num_devices": len(devices), "config": cfg.to_dict(),
           "train": {}, "infer_ms": {}}
    state = None
    for b in batch_sizes:
        c = dataclasses.replace(cfg, batch_size=b, steps_per_call=steps)
        tr = Trainer(c, devices)
        state = tr.init_state(jax.random.PRNGKey(0))
        data = tr.device_data(img, act, np.arange(num_points), np.ones(num_points), np.arange(0))
        t, state, _ = _time_runs(tr.run, state, data, steps, repeats)
        sps = steps / t
        out["train"][str(b)] = {"steps_per_s": sps, "projected_100k_min": 100_000 / sps / 60}
    stats = {"min": act.reshape(-1, cfg.action_dim).min(0), "max": act.reshape(-1, cfg.action_dim).max(0)}
    policy = Policy(cfg, jax.device_put(state.ema_params, devices[0]), stats)
    for b in infer_batches:
        x = jax.device_put(img[:b], devices[0])
        jax.block_until_ready(policy.act(x, jax.random.PRNGKey(0)))
        times = []
        for i in range(max(repeats, 5)):
            t0 = time.perf_counter()
            jax.block_until_ready(policy.act(x, jax.random.PRNGKey(i)))
            times.append(time.perf_counter() - t0)
        out["infer_ms"][str(b)] = 1000 * statistics.median(times)
    return out


def _memory(device) -> dict:
    """Device memory figures where the backend keeps them (GPU: bytes in use and the process's
    high-water mark; CPU: none)."""
    stats = getattr(device, "memory_stats", lambda: None)()
    if not stats:
        return {}
    return {k: int(stats[k]) for k in ("bytes_in_use", "peak_bytes_in_use", "bytes_limit") if k in stats}


def bench_group(group_sizes=(1, 2, 4, 8), dtypes=("bfloat16", "float32"), batch_size: int = 64, steps: int = 100,
                cfg: PolicyConfig | None = None, repeats: int = 3, num_points: int = 2048, device=None,
                analyse_memory: bool = False, on_row=None, formulations=("vmap",)) -> dict:
    """Times grouped training (`opgen_jax.policy.group`): M models, each on its own copy of a
    synthetic dataset, trained by one vmapped step on one device.

    Args:
      group_sizes: the M to time, in order (ascending keeps the peak-memory column meaningful:
        the backend's peak is the process's high-water mark).
      dtypes: compute dtypes to time.
      batch_size: each model's batch.
      steps: steps per timed call (one lax.scan on accelerators, step by step on CPU).
      cfg: policy config (default the paper's sizes).
      repeats: timed calls; the median is reported.
      num_points: samples of each model's dataset.
      device: the device (default the first local one).
      analyse_memory: also ask XLA for the compiled program's size (`program_bytes`); this
        compiles every program a second time (`lower().compile()` does not fill jit's cache), which
        doubled the benchmark's wall time on an H100 (2026-12-15).
      on_row: called with each row as soon as it is measured (a long run shows progress).
      formulations: GroupTrainer formulations to time ("vmap", "loop"); M = 1 is timed once.

    Returns:
      {"device", "config", "num_params", "rows": [{"dtype", "formulation", "M", "model_steps_per_s",
      "steps_per_s", "speedup_vs_M1", "step_ms", "program_bytes", "memory": {...}}]}, where
      program_bytes is XLA's own account of the compiled program (arguments + outputs + temporaries,
      less aliased donations) and memory the backend's counters after the timed calls.
    """
    cfg = cfg or PolicyConfig()
    device = device or jax.local_devices()[0]
    rng = np.random.default_rng(0)
    s = cfg.image_size
    img = rng.integers(0, 256, (num_points, s, s, 3), dtype=np.uint8)
    act = rng.uniform(-1, 1, (num_points, cfg.pred_horizon, cfg.action_dim)).astype(np.float32)
    out = {"device": device.device_kind, "config": cfg.to_dict(), "rows": []}
    for dtype in dtypes:
        c = dataclasses.replace(cfg, batch_size=batch_size, steps_per_call=steps, compute_dtype=dtype)
        base = None
        for form, m in [(f, m) for f in formulations for m in group_sizes]:
            if m == 1 and form != formulations[0]:
                continue  # one model: the formulations are the same program
            gt = GroupTrainer(c, device, form)
            host = gt.lone.host_data(img, act, np.arange(num_points), np.ones(num_points), np.arange(0))
            data = gt.put(stack_data([host] * m))
            states = [gt.lone.init_state(jax.random.PRNGKey(i)) for i in range(m)]
            out["num_params"] = int(sum(x.size for x in jax.tree.leaves(states[0].params)))
            state = gt.put(jax.tree.map(lambda *xs: np.stack([np.asarray(x) for x in xs]), *states))
            del states
            program_bytes = None
            if gt._fuse and analyse_memory:
                try:
                    mem = gt._run.lower(state, data, steps).compile().memory_analysis()
                    program_bytes = int(mem.argument_size_in_bytes + mem.output_size_in_bytes
                                        + mem.temp_size_in_bytes - mem.alias_size_in_bytes)
                except Exception:  # memory_analysis is optional per backend
                    program_bytes = None
            t, state, losses = _time_runs(gt.run, state, data, steps, repeats)
            sps = steps / t
            base = base or m * sps
            out["rows"].append({"dtype": dtype, "formulation": form, "M": m, "model_steps_per_s": m * sps, "steps_per_s": sps,
                                "speedup_vs_M1": m * sps / base, "step_ms": 1000 * t / steps,
                                "program_bytes": program_bytes, "memory": _memory(device), "conv_impl": c.conv_impl,
                                "finite": bool(np.isfinite(np.asarray(losses)).all())})
            if on_row is not None:
                on_row(out["rows"][-1])
            del state, data, gt
    return out


VARIANTS = ("base", "flat_opt", "spc500", "matmul", "mu_bf16", "no_ema")


def bench_step_variants(variants=VARIANTS, dtype: str = "bfloat16", batch_size: int = 64, steps: int = 100,
                        cfg: PolicyConfig | None = None, repeats: int = 3, num_points: int = 2048,
                        device=None, on_row=None) -> dict:
    """Times the lone training step under candidate fusions (the step is launch- and latency-bound):

    - "base": the trainer as it is (`steps` steps fused into one lax.scan on accelerators);
    - "flat_opt": AdamW through `optax.flatten` (the update of all ~200 parameter arrays as one
      vector: a few large kernels instead of one small one per array; same numbers, other
      optimiser-state layout, so a trainer change would need a config switch);
    - "spc500": 5x longer scans (steps_per_call=500): what per-call dispatch and the host sync
      still cost;
    - "matmul": the convolutions as patches times a matrix (`policy.conv_impl=matmul`);
    - "mu_bf16": AdamW's first moment kept in bfloat16 (`optax.adamw(mu_dtype=...)`): 4 of AdamW's
      ~28 bytes per parameter less (probes how much the optimiser's traffic costs);
    - "no_ema": `policy.use_ema=false`, the EMA's read-modify-write of every parameter gone (an
      upper bound on what updating it less often could save; not the paper's training).

    `on_row(name, out)` is called as each variant is measured, with the result so far (a call cut
    short by a time limit keeps the variants it measured: on an H200 on 2026-12-21 three variants
    did not finish within 170 s and, printed only at the end, were all lost).

    Returns:
      {"device", "dtype", "batch_size", "variants": {name: steps_per_s}}.
    """
    import optax

    cfg = cfg or PolicyConfig()
    device = device or jax.local_devices()[0]
    rng = np.random.default_rng(0)
    s = cfg.image_size
    img = rng.integers(0, 256, (num_points, s, s, 3), dtype=np.uint8)
    act = rng.uniform(-1, 1, (num_points, cfg.pred_horizon, cfg.action_dim)).astype(np.float32)
    out = {"device": device.device_kind, "dtype": dtype, "batch_size": batch_size, "variants": {}}
    for v in variants:
        n = 5 * steps if v == "spc500" else steps
        c = dataclasses.replace(cfg, batch_size=batch_size, steps_per_call=n, compute_dtype=dtype,
                                conv_impl="matmul" if v == "matmul" else cfg.conv_impl,
                                use_ema=cfg.use_ema and v != "no_ema")
        tr = Trainer(c, [device])
        if v == "flat_opt":
            tr.tx = optax.flatten(tr.tx)  # before init_state: the state carries its optimiser
        elif v == "mu_bf16":
            tr.tx = make_optimizer(c, mu_dtype=jax.numpy.bfloat16)
        state = tr.init_state(jax.random.PRNGKey(0))
        data = tr.device_data(img, act, np.arange(num_points), np.ones(num_points), np.arange(0))
        t, state, _ = _time_runs(tr.run, state, data, n, repeats)
        out["variants"][v] = n / t
        del state, data, tr
        if on_row is not None:
            on_row(v, out)
    return out


def group_table(res: dict) -> str:
    """The M rows of `bench_group` as a text table."""
    lines = [f"grouped policy training on {res['device']} ({res['num_params'] / 1e6:.1f} M parameters per model)",
             f"{'dtype':9s} {'form':5s} {'M':>3s} {'model-steps/s':>14s} {'steps/s':>9s} {'x M=1':>6s} {'ms/step':>8s} "
             f"{'program MiB':>12s} {'peak MiB':>9s}"]
    for r in res["rows"]:
        prog = f"{r['program_bytes'] / 2**20:.0f}" if r["program_bytes"] else "-"
        peak = r["memory"].get("peak_bytes_in_use")
        lines.append(f"{r['dtype']:9s} {r['formulation']:5s} {r['M']:3d} {r['model_steps_per_s']:14.1f} {r['steps_per_s']:9.1f} "
                     f"{r['speedup_vs_M1']:6.2f} {r['step_ms']:8.2f} {prog:>12s} "
                     f"{(f'{peak / 2**20:.0f}' if peak else '-'):>9s}")
    return "\n".join(lines)


def rows_from_files(paths) -> list[dict]:
    """Grouped-benchmark rows from `--out` JSON files ({"rows": [...]}) or logs with one JSON row per line."""
    rows = []
    for p in paths:
        text = Path(p).read_text()
        try:
            obj = json.loads(text)
            found = obj.get("rows", [obj]) if isinstance(obj, dict) else obj  # a log of one row parses whole
            rows += [dict(r, source=str(p)) for r in found]
        except ValueError:
            for line in text.splitlines():
                row = json.loads(line) if line.startswith("{") and line.rstrip().endswith("}") else {}
                if "M" in row:  # a grouped row, not a variant's line
                    rows.append(dict(row, source=str(p)))
    return rows


def peak_cells(rows: list[dict]) -> list[str]:
    """Each row's peak memory (GiB) as a table cell. The device's `peak_bytes_in_use` is the
    process's running maximum (JAX cannot reset it), so a row whose peak does not exceed an earlier
    row's of the same file shows only a bound, "≤ x"; "–" where none was recorded."""
    cells, high = [], {}
    for r in rows:
        peak = (r.get("memory") or {}).get("peak_bytes_in_use")
        src = r.get("source")
        if not peak:
            cells.append("–")
            continue
        bound = peak <= high.get(src, 0)
        high[src] = max(high.get(src, 0), peak)
        cells.append(("≤ " if bound else "") + f"{peak / 2**30:.1f}")
    return cells


def group_markdown(rows: list[dict]) -> str:
    """The rows as the Performance docs' markdown table (aggregate model-steps/s, speed-up, peak memory)."""
    from opgen_jax.report.tables import markdown_table

    body = []
    for r, peak in zip(rows, peak_cells(rows), strict=True):
        form = r.get("formulation", "vmap") + (", matmul conv" if r.get("conv_impl") == "matmul" else "")
        body.append((r["dtype"], form, r["M"], f"{r['model_steps_per_s']:.0f}", f"{r['speedup_vs_M1']:.2f}",
                     peak, str(Path(r["source"]).parent).split("results/")[-1]))
    return markdown_table(("dtype", "formulation", "M", "model-steps/s", "× M = 1", "peak GiB", "results folder"),
                          body, align="llrrrrl")


def progress(out_path):
    """The callbacks that show a long benchmark's rows as they come and keep them: each row is
    printed as one JSON line (flushed: `rows_from_files` reads such logs), and `out_path`, if given,
    is rewritten atomically with everything measured so far (marked `"partial": true` until the
    benchmark's own complete result replaces it), so a run killed by a time limit loses only the
    row it was measuring. Returns (on_group_row(row), on_variant(name, out))."""
    rows = []

    def on_group_row(row):
        rows.append(row)
        print(json.dumps(row), flush=True)
        _write(out_path, {"rows": rows, "partial": True})

    def on_variant(name, out):
        print(json.dumps({"variant": name, "steps_per_s": out["variants"][name]}), flush=True)
        _write(out_path, {**out, "partial": True})

    return on_group_row, on_variant


def _write(out_path, res):
    if out_path:
        with atomic_path(out_path) as tmp:
            tmp.write_text(json.dumps(res, indent=2) + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--small", action="store_true", help="tiny network (CPU smoke run)")
    ap.add_argument("--table", nargs="+", metavar="FILE",
                    help="print the markdown table of grouped rows from --out files or logs, then exit")
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--batch-sizes", type=int, nargs="+", default=[64, 256])
    ap.add_argument("--bf16", action="store_true")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--group", action="store_true", help="grouped training: M models in one vmapped step")
    ap.add_argument("--group-sizes", type=int, nargs="+", default=[1, 2, 4, 8])
    ap.add_argument("--dtypes", nargs="+", default=["bfloat16", "float32"])
    ap.add_argument("--formulations", nargs="+", default=["vmap"], help="vmap and/or loop (GroupTrainer)")
    ap.add_argument("--conv-impl", default="lax", choices=["lax", "matmul"],
                    help="the convolutions' form (policy.conv_impl) for --group and the plain benchmark")
    ap.add_argument("--variants", nargs="*", help=f"time the lone step's candidate fusions {VARIANTS}")
    ap.add_argument("--out", help="write the JSON result here")
    args = ap.parse_args()
    if args.table:
        print(group_markdown(rows_from_files(args.table)))
        return
    kw = dict(SMALL) if args.small else {}
    kw["conv_impl"] = args.conv_impl
    on_group_row, on_variant = progress(args.out)
    if args.variants is not None:
        res = bench_step_variants(tuple(args.variants) or VARIANTS, args.dtypes[0], args.batch_sizes[0], args.steps,
                                  cfg=PolicyConfig(**kw), repeats=args.repeats, num_points=256 if args.small else 2048,
                                  on_row=on_variant)
        print(json.dumps(res, indent=2))
        _write(args.out, res)
        return
    if args.group:
        res = bench_group(tuple(args.group_sizes), tuple(args.dtypes), batch_size=args.batch_sizes[0],
                          steps=args.steps, cfg=PolicyConfig(**kw), repeats=args.repeats,
                          num_points=256 if args.small else 2048, formulations=tuple(args.formulations),
                          on_row=on_group_row)
        print(group_table(res))
        _write(args.out, res)
        return
    if args.bf16:
        kw["compute_dtype"] = "bfloat16"
    res = bench_policy(tuple(args.batch_sizes), args.steps, cfg=PolicyConfig(**kw), repeats=args.repeats)
    res.pop("config")
    print(json.dumps(res, indent=2))
    _write(args.out, res)


if __name__ == "__main__":
    main()
