# ruff: noqa
"""One-off check run on the H100, 2026-12-13 (its output: seg.json, seg_gpu.log beside it):
render vs render_segmented timing, exactness on cuda:0 and against the CPU device, pageable vs pinned host copies."""
import json, os, statistics, time
import numpy as np
import warp as wp
from opgen_jax.world import render as R
from opgen_jax.world import _warp_render as _wr
from opgen_jax.geometry import Cameras, Intrinsics, look_at

dev = os.environ.get("DEV", "cuda:0")
out = {}
for n in tuple(int(x) for x in os.environ.get("NS", "1000,20000").split(",")):
    r = R.bench_render(n_cameras=n, repeats=5, device=dev)
    for k in ("host_times_s", "segmented_times_s", "device_times_s"):
        r.pop(k)
    out[f"bench_render_{n}"] = r
    print(json.dumps(r), flush=True)

# exactness on the device, 20k bench cameras, with several launches
scene = R.build_scene(R._bench_object(), table=True, device=dev)
rng = np.random.default_rng(0); n = int(os.environ.get("N", "20000"))
az = rng.uniform(0, 2*np.pi, n); el = rng.uniform(0.26, 1.3, n); rad = rng.uniform(0.15, 0.3, n)
eye = np.stack([rad*np.cos(el)*np.cos(az), rad*np.cos(el)*np.sin(az), rad*np.sin(el)], 1)
poses = np.asarray(look_at(eye, np.tile([0, 0, 0.06], (n, 1))).wxyz_xyz)
cams = Cameras(poses=poses, intrinsics=Intrinsics.from_fov(60, 64, 64))
ref = R.render(scene, cams)
for mr in (R.MAX_RAYS_PER_LAUNCH, 4096 * 777 + 3):
    seg = R.render_segmented(scene, cams, max_rays_per_launch=mr)
    out[f"exact_{mr}"] = bool(np.array_equal(seg, np.where(ref.mask[..., None], ref.rgb, 0)))
    # render itself must be unchanged by the kernel edit: compare with the CPU oracle on a subset
print("exact", out, flush=True)
cpu_scene = R.build_scene(R._bench_object(), table=True, device="cpu")
sub = Cameras(poses=poses[:200], intrinsics=cams.intrinsics)
rc = R.render(cpu_scene, sub); sc = R.render_segmented(cpu_scene, sub)
out["cpu_vs_cuda_rgb_mismatch_frac"] = float((rc.rgb != ref.rgb[:200]).any(-1).mean())
out["cpu_vs_cuda_seg_mismatch_frac"] = float((sc != R.render_segmented(scene, sub)).any(-1).mean())

# pageable (render_segmented as written) vs a pinned output array, 20k cams in batches of 4096
def seg_pinned(cams):
    fill = (0, 0, 0)
    intr, N, per_launch, cam_R, cam_t, params = R._launch_all(scene, cams, (0, 0, 0), R.DEFAULT_LIGHT_DIR, 0.35, True, R.MAX_RAYS_PER_LAUNCH)
    W, H = intr[4], intr[5]
    host = wp.empty(N * H * W * 3, dtype=wp.uint8, device="cpu", pinned=True)
    bufs = _wr.allocate_segmented(min(N, per_launch) * H * W, dev)
    for first in range(0, N, per_launch):
        k = min(per_launch, N - first)
        _wr.launch_render(scene._warp, cam_R, cam_t, first, k, 0, outputs=bufs, fill=fill, **params)
        wp.copy(host, bufs[0], dest_offset=first * H * W * 3, count=k * H * W * 3)
    wp.synchronize_device(dev)
    return host.numpy().reshape(N, H, W, 3)

def batches(fn, into=True):
    res = np.empty((n, 64, 64, 3), np.uint8) if into else None
    for s in range(0, n, 4096):
        o = fn(Cameras(poses=poses[s:s + 4096], intrinsics=cams.intrinsics))
        if into:
            res[s:s + 4096] = o
    return res

variants = {
    "render_host_4096": lambda: batches(lambda c: R.render(scene, c), into=False),
    "render_host_segment_into_4096": lambda: batches(lambda c: (lambda o: np.where(o.mask[..., None], o.rgb, 0))(R.render(scene, c))),
    "segmented_pageable_4096_into": lambda: batches(lambda c: R.render_segmented(scene, c)),
    "segmented_pinned_4096_into": lambda: batches(seg_pinned),
    "segmented_pageable_20k_one_call": lambda: R.render_segmented(scene, cams),
    "segmented_pinned_20k_one_call": lambda: seg_pinned(cams),
    "device_only_20k": lambda: (R.render_warp(scene, cams, to_jax=False), wp.synchronize_device(dev)),
}
assert np.array_equal(batches(seg_pinned), batches(lambda c: R.render_segmented(scene, c)))
for name, fn in variants.items():
    fn()
    ts = []
    for _ in range(5):
        t0 = time.perf_counter(); fn(); ts.append(time.perf_counter() - t0)
    out[name] = statistics.median(ts)
    print(name, out[name], flush=True)
json.dump(out, open(os.path.join(os.environ["OUT"], "seg.json"), "w"), indent=1)
