"""Benchmark of the diffusion policy: training steps/s and DDIM inference latency (warm-up excluded).

Usage: python -m opgen_jax.bench.policy_bench [--small] [--steps N] [--batch-sizes 64 256]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import time

import jax
import numpy as np

from opgen_jax.policy import Policy, PolicyConfig
from opgen_jax.policy.train import Trainer

SMALL = dict(resnet_width=8, down_dims=(32, 64), diffusion_step_embed_dim=32)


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
        state, losses = tr.run(state, data, steps)
        jax.block_until_ready(losses)
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            state, losses = tr.run(state, data, steps)
            jax.block_until_ready(losses)
            times.append(time.perf_counter() - t0)
        sps = steps / statistics.median(times)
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


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--small", action="store_true", help="tiny network (CPU smoke run)")
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--batch-sizes", type=int, nargs="+", default=[64, 256])
    ap.add_argument("--bf16", action="store_true")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    kw = dict(SMALL) if args.small else {}
    if args.bf16:
        kw["compute_dtype"] = "bfloat16"
    res = bench_policy(tuple(args.batch_sizes), args.steps, cfg=PolicyConfig(**kw), repeats=args.repeats)
    res.pop("config")
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
