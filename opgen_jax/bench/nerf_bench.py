"""Benchmark: time to fit a hash-grid field to a target held-out PSNR, and render throughput.

Runs on whatever JAX backend is active. Scene: an analytic sphere coloured by its normal plus a
smooth longitudinal texture, rendered exactly (float64 ray-sphere) from `n_views` Fibonacci-spiral
cameras; 20 held-out cameras on a rotated spiral. GPU: the default (paper) `NerfConfig`; CPU: the
smoke preset. Compile time is excluded (a warm-up fit and render first), every timing is taken
after `block_until_ready`.

    python -m opgen_jax.bench.nerf_bench [--n-views 100] [--res 64] [--target 30]
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np

from opgen_jax.geometry import Cameras, Intrinsics, Views, look_at
from opgen_jax.nerf import NerfConfig, fit, render

CENTER = np.array([0.0, 0.0, 0.06])
RADIUS = 0.06


def _cameras(n: int, res: int, phase: float = 0.0, dist: float = 0.32) -> Cameras:
    i = np.arange(n) + 0.5
    z = 1.0 - 1.8 * i / n
    phi = np.pi * (3.0 - np.sqrt(5.0)) * np.arange(n) + phase
    r = np.sqrt(1.0 - z * z)
    eyes = CENTER + dist * np.stack([r * np.cos(phi), r * np.sin(phi), z], -1)
    tgt = np.broadcast_to(CENTER, eyes.shape)
    poses = look_at(jnp.asarray(eyes, jnp.float32), jnp.asarray(tgt, jnp.float32)).wxyz_xyz
    return Cameras(poses=poses, intrinsics=Intrinsics.from_fov(40.0, res, res))


def _render_gt(cams: Cameras) -> Views:
    intr = cams.intrinsics
    T = jaxlie.SE3(jnp.asarray(cams.poses))
    R = np.asarray(T.rotation().as_matrix(), np.float64)
    o = np.asarray(T.translation(), np.float64)
    u = (np.arange(intr.width) + 0.5 - intr.cx) / intr.fx
    v = (np.arange(intr.height) + 0.5 - intr.cy) / intr.fy
    uu, vv = np.meshgrid(u, v)
    dc = np.stack([uu, vv, np.ones_like(uu)], -1)
    dc /= np.linalg.norm(dc, axis=-1, keepdims=True)
    d = np.einsum("nij,hwj->nhwi", R, dc)
    oc = o[:, None, None] - CENTER
    b = np.sum(oc * d, -1)
    disc = b * b - (np.sum(oc * oc, -1) - RADIUS**2)
    hit = disc > 0
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    n = (o[:, None, None] + t[..., None] * d - CENTER) / RADIUS
    lon = np.arctan2(n[..., 1], n[..., 0])
    col = np.stack([0.5 + 0.4 * n[..., 0], 0.5 + 0.3 * np.sin(4 * lon) * (1 - n[..., 2] ** 2),
                    0.5 + 0.4 * n[..., 2]], -1)
    col = np.where(hit[..., None], col, 0.0)
    return Views(images=np.rint(np.clip(col, 0, 1) * 255).astype(np.uint8), masks=hit, cameras=cams)


def _psnr(a, b) -> float:
    return float(-10.0 * np.log10(max(float(np.mean((np.asarray(a) - np.asarray(b)) ** 2)), 1e-12)))


def bench_nerf(n_views: int = 100, res: int = 64, target_psnr: float = 30.0, device=None,
               cfg: NerfConfig | None = None, max_steps: int = 5000, render_views: int = 2000,
               seed: int = 0, render_chunk: int = 2**16) -> dict:
    """Fit-to-target time and render throughput.

    Args:
      n_views: training views.
      res: image side in pixels.
      target_psnr: held-out PSNR (dB) at which the fit clock stops.
      device: a `jax.Device` (default: the first of the default backend).
      cfg: field config (default: paper config on GPU, smoke preset on CPU).
      max_steps: give up after this many steps.
      render_views: cameras rendered in the throughput measurement.
      seed: PRNG seed.
      render_chunk: rays per network call in the throughput measurement.

    Returns:
      dict with device, time_to_target_s (None if not reached), steps, psnr, compile_s,
      step_ms, render_rays_per_s.
    """
    device = device or jax.devices()[0]
    on_cpu = device.platform == "cpu"
    box = dict(center=tuple(CENTER), half_size=0.075)
    if cfg is None:
        cfg = NerfConfig.smoke(**box) if on_cpu else NerfConfig(**box)
    cfg = cfg.replace(n_steps=max_steps, steps_per_chunk=min(cfg.steps_per_chunk, 25 if not on_cpu else 50))
    with jax.default_device(device):
        train = _render_gt(_cameras(n_views, res))
        test = _render_gt(_cameras(20, res, phase=0.7, dist=0.3))
        gt = np.asarray(test.images, np.float32) / 255.0
        key = jax.random.key(seed)

        t0 = time.perf_counter()  # warm-up: compile the training chunk and the renderer
        warm = fit(train, cfg, key, progress=False, callback=lambda f, s: True)
        jax.block_until_ready(render(warm, test.cameras)[0])
        compile_s = time.perf_counter() - t0

        log = {"train_s": 0.0, "t": time.perf_counter(), "psnr": 0.0, "steps": 0}

        def cb(field, step):
            jax.block_until_ready(field.params)
            log["train_s"] += time.perf_counter() - log["t"]
            rgb = render(field, test.cameras)[0]
            log["psnr"], log["steps"] = _psnr(rgb, gt), step
            log["t"] = time.perf_counter()
            return log["psnr"] >= target_psnr

        log["t"] = time.perf_counter()
        field = fit(train, cfg, key, progress=False, callback=cb)
        reached = log["psnr"] >= target_psnr

        cams = _cameras(render_views, res, phase=0.3)
        jax.block_until_ready(render(field, cams, chunk=render_chunk))
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            jax.block_until_ready(render(field, cams, chunk=render_chunk))
            times.append(time.perf_counter() - t0)
        rays = render_views * res * res
    return {
        "device": device.device_kind, "platform": device.platform, "n_views": n_views, "res": res,
        "target_psnr": target_psnr, "reached": reached,
        "time_to_target_s": log["train_s"] if reached else None,
        "steps": log["steps"], "psnr": log["psnr"], "compile_s": compile_s,
        "step_ms": 1e3 * log["train_s"] / max(log["steps"], 1),
        "render_rays_per_s": rays / float(np.median(times)),
        "config": {k: v for k, v in cfg.to_dict().items()
                   if k in ("n_levels", "log2_table_size", "finest_resolution", "n_samples",
                            "batch_rays", "occ_resolution", "compute_dtype")},
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n-views", type=int, default=100)
    p.add_argument("--res", type=int, default=64)
    p.add_argument("--target", type=float, default=30.0)
    p.add_argument("--max-steps", type=int, default=5000)
    p.add_argument("--render-views", type=int, default=2000)
    p.add_argument("--set", nargs="*", default=[], help="NerfConfig overrides, key=value")
    a = p.parse_args()
    cfg = None
    if a.set:
        dev = jax.devices()[0]
        box = dict(center=tuple(CENTER), half_size=0.075)
        base = NerfConfig.smoke(**box) if dev.platform == "cpu" else NerfConfig(**box)
        kw = {}
        for kv in a.set:
            k, v = kv.split("=", 1)
            kw[k] = type(getattr(base, k))(v) if not isinstance(getattr(base, k), bool) else v == "True"
        cfg = base.replace(**kw)
    r = bench_nerf(a.n_views, a.res, a.target, cfg=cfg, max_steps=a.max_steps,
                   render_views=a.render_views)
    print(json.dumps(r, indent=1))


if __name__ == "__main__":
    main()
