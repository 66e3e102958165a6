"""`opgen bench`: every stage's benchmark, warm-up excluded, medians of repeats, device printed.

The measuring functions live beside the code they measure (`evaluate.bench.bench_rollouts`) or in
this package's modules (GT renderer, radiance field, ATG, policy, physics), each also a script:
`python -m opgen_jax.bench.<name>_bench --help`.
"""

from __future__ import annotations

import importlib
import json
import time
from collections.abc import Callable

from opgen_jax.errors import ConfigError

__all__ = ["STAGES", "run_bench"]


def _bench_fn(module: str, fn: str) -> Callable:
    """`opgen_jax.bench.<module>.<fn>`, imported only when its stage is benchmarked (each pulls in
    its own heavy dependencies)."""
    return getattr(importlib.import_module(f"opgen_jax.bench.{module}"), fn)


def _render(small: bool) -> dict:
    bench_render = _bench_fn("render_bench", "bench_render")
    out = {"gt_1000_cameras": bench_render(n_cameras=200 if small else 1000, repeats=3 if small else 5)}
    if not small:
        out["gt_20000_cameras"] = bench_render(n_cameras=20000, repeats=3)
    return out


def _nerf(small: bool) -> dict:
    return _bench_fn("nerf_bench", "bench_nerf")(**({"n_views": 40, "max_steps": 600} if small else {}))


def _atg(small: bool) -> dict:
    return _bench_fn("atg_bench", "bench_atg")(num_points=2000 if small else 20000, repeats=1 if small else 3)


def _policy(small: bool) -> dict:
    from opgen_jax.policy import PolicyConfig

    fn = _bench_fn("policy_bench", "bench_policy")
    group = _bench_fn("policy_bench", "bench_group")
    if small:
        tiny = PolicyConfig(resnet_width=8, down_dims=(32, 64), diffusion_step_embed_dim=32)
        out = fn(batch_sizes=(64,), steps=20, repeats=1, cfg=tiny)
        out["group"] = group(group_sizes=(1, 2), dtypes=("float32",), steps=4, repeats=1, cfg=tiny, num_points=256)
    else:
        out = fn()
        out["group"] = group()  # M = 1, 2, 4, 8 at batch 64, bf16 and fp32
    print(_bench_fn("policy_bench", "group_table")(out["group"]), flush=True)
    return out


def _eval(small: bool) -> dict:
    from opgen_jax.evaluate.bench import bench_rollouts

    return bench_rollouts(n=20 if small else 200, steps=40 if small else 200)


def _physics(small: bool) -> dict:
    fn = _bench_fn("physics_bench", "bench_physics")
    if small:
        return fn(n=8, backends=("serial", "rollout"))
    import jax

    gpu = jax.default_backend() == "gpu"
    return fn(n=200, backends=("serial", "rollout", "mjx") if gpu else ("serial", "rollout"))


STAGES: dict[str, Callable[[bool], dict]] = {
    "render": _render,
    "nerf": _nerf,
    "atg": _atg,
    "policy": _policy,
    "eval": _eval,
    "physics": _physics,
}


def run_bench(stages: list[str] | None = None, *, small: bool = False, out: str | None = None) -> dict:
    """Runs the named stage benchmarks (all by default) and returns {stage: figures}."""
    import jax

    stages = stages or list(STAGES)
    bad = [s for s in stages if s not in STAGES]
    if bad:
        raise ConfigError(f"unknown bench stage(s) {bad}; valid: {', '.join(STAGES)}")
    dev = jax.devices()[0]
    results = {"device": f"{dev.platform}:{getattr(dev, 'device_kind', '')}",
               "date": time.strftime("%Y-%m-%d"), "small": small}
    for s in stages:
        print(f"[bench] {s} ...", flush=True)
        t0 = time.perf_counter()
        results[s] = STAGES[s](small)
        print(f"[bench] {s} done in {time.perf_counter() - t0:.1f} s", flush=True)
    if out:
        from opgen_jax.io import write_json

        write_json(results, out)
    print(json.dumps(results, indent=1, default=str)[:20000])
    return results
