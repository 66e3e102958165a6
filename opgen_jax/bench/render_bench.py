"""Benchmark of the GT renderer: N cameras of 64x64 on a ~20k-triangle textured object, in one call.

`bench_render` times it (warm-up excluded, median of repeats; `opgen bench` calls it) and `main`
prints the device and rays/s for host outputs (`render`, numpy), the segmented rgb alone
(`render_segmented`, numpy: the dataset stage's path) and device outputs (`render_warp`).
Takes ~1 min on a 2-core CPU with the defaults; a second or so on a GPU.

    python -m opgen_jax.bench.render_bench --cameras 1000 [--repeats 5] [--device cpu|cuda:0]
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import numpy as np
import warp as wp

from opgen_jax.geometry.cameras import Cameras, Intrinsics
from opgen_jax.geometry.se3 import look_at
from opgen_jax.world.assets import textured_bumpy_sphere
from opgen_jax.world.render import build_scene, render, render_segmented, render_warp

__all__ = ["bench_render"]


def bench_render(n_cameras: int = 1000, repeats: int = 5, device: str | None = None, size: int = 64) -> dict:
    """Times `render` (host outputs), `render_segmented` (host segmented rgb, the dataset stage's path)
    and `render_warp` (device outputs) on a ~20k-triangle textured object.

    Cameras look at the object from a seeded random spread of positions (radius 0.15-0.3 m, above the
    table). The first call (kernel compile, BVH warm-up) is excluded; the median of `repeats` is reported.

    Returns:
      dict with device, n_cameras, size, n_faces, rays, median seconds and rays/s of the three paths.
    """
    scene = build_scene(textured_bumpy_sphere(), table=True, device=device)
    device = scene.device  # build_scene's default: "cuda:0" when warp sees a GPU, else "cpu"
    rng = np.random.default_rng(0)
    az = rng.uniform(0, 2 * np.pi, n_cameras)
    el = rng.uniform(np.deg2rad(15), np.deg2rad(75), n_cameras)
    rad = rng.uniform(0.15, 0.3, n_cameras)
    eye = np.stack([rad * np.cos(el) * np.cos(az), rad * np.cos(el) * np.sin(az), rad * np.sin(el)], 1)
    target = np.array([0.0, 0.0, 0.06]) + rng.normal(0, 0.01, (n_cameras, 3))
    poses = np.asarray(look_at(eye, target).wxyz_xyz)
    cams = Cameras(poses=poses, intrinsics=Intrinsics.from_fov(60, size, size))

    def timed(fn) -> list[float]:
        fn()  # warm-up: compile and first launch
        out = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            fn()
            out.append(time.perf_counter() - t0)
        return out

    def host():
        render(scene, cams)

    def segmented():
        render_segmented(scene, cams)

    def dev():
        o = render_warp(scene, cams, to_jax=False)
        wp.synchronize_device(device)
        return o

    t_host = timed(host)
    t_seg = timed(segmented)
    t_dev = timed(dev)
    rays = n_cameras * size * size
    mask_frac = float(render(scene, Cameras(poses=poses[:16], intrinsics=cams.intrinsics)).mask.mean())
    res = {
        "device": device,
        "device_name": str(wp.get_device(device).name),
        "jax_backend": jax.default_backend(),
        "n_cameras": n_cameras,
        "size": size,
        "n_faces": int(len(scene.face_object_id)),
        "rays": rays,
        "object_pixel_fraction": mask_frac,
        "host_median_s": float(np.median(t_host)),
        "host_rays_per_s": rays / float(np.median(t_host)),
        "segmented_median_s": float(np.median(t_seg)),
        "segmented_rays_per_s": rays / float(np.median(t_seg)),
        "device_median_s": float(np.median(t_dev)),
        "device_rays_per_s": rays / float(np.median(t_dev)),
        "host_times_s": t_host,
        "segmented_times_s": t_seg,
        "device_times_s": t_dev,
    }
    return res


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cameras", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--size", type=int, default=64, help="image side in pixels")
    parser.add_argument("--device", default=None, help='warp device, default "cuda:0" if available else "cpu"')
    parser.add_argument("--json", action="store_true", help="print the full result dict as JSON")
    args = parser.parse_args()
    res = bench_render(n_cameras=args.cameras, repeats=args.repeats, device=args.device, size=args.size)
    if args.json:
        print(json.dumps(res, indent=2))
    print(
        f"device {res['device']} ({res['device_name']}), {res['n_faces']} faces, "
        f"{res['n_cameras']} cameras x {res['size']}x{res['size']} = {res['rays']} rays\n"
        f"  render (numpy out):  median {res['host_median_s'] * 1e3:.1f} ms  "
        f"{res['host_rays_per_s'] / 1e6:.2f} Mrays/s  {res['n_cameras'] / res['host_median_s']:.0f} images/s\n"
        f"  render_segmented (numpy rgb): median {res['segmented_median_s'] * 1e3:.1f} ms  "
        f"{res['segmented_rays_per_s'] / 1e6:.2f} Mrays/s  {res['n_cameras'] / res['segmented_median_s']:.0f} images/s\n"
        f"  render_warp (device): median {res['device_median_s'] * 1e3:.1f} ms  "
        f"{res['device_rays_per_s'] / 1e6:.2f} Mrays/s  {res['n_cameras'] / res['device_median_s']:.0f} images/s"
    )


if __name__ == "__main__":
    main()
