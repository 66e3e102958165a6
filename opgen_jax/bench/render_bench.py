"""Benchmark of the GT renderer: N cameras of 64x64 on a ~20k-triangle textured object, in one call.

Runs `opgen_jax.world.render.bench_render` (warm-up excluded, median of repeats) and prints the device
and rays/s for host outputs (`render`, numpy), the segmented rgb alone (`render_segmented`, numpy: the
dataset stage's path) and device outputs (`render_warp`).
Takes ~1 min on a 2-core CPU with the defaults; a second or so on a GPU.

    python -m opgen_jax.bench.render_bench --cameras 1000 [--repeats 5] [--device cpu|cuda:0]
"""

from __future__ import annotations

import argparse
import json

from opgen_jax.world.render import bench_render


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
