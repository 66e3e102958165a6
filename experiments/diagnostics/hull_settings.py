"""The `hull` generator's silhouettes on the six built-in tasks under hull setting variants (CPU,
about 2 s per task and setting; the demos are recorded at the default `DemoConfig`, seed 0).

    python experiments/diagnostics/hull_settings.py default smooth_sigma=0.5,mask_margin_px=-1.6 [--runs /tmp/hs]

Per task and setting: the near-bottleneck area ratio and IoU of the hull's own views against the
true object (the probes within 3 cm of the bottleneck: `generation.stage.silhouette_metrics`), the
IoU over the far ring scan, and the mean IoU of the hull's silhouettes with its own five input masks
(a visual hull would reproduce those exactly; erosion, the symmetry step and smoothing lose some).
The silhouettes are the generator's: with `view_silhouette=true` the outline moved to the input masks.
The true object is read here only to measure the generator.
"""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np

TASKS = ("drill", "mug", "plane", "coffee_pot", "bin", "fryer")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("settings", nargs="+", help="'default' or comma-separated generator.hull key=value pairs")
    ap.add_argument("--runs", default="/tmp/hull_settings", help="folder for the six demos (reused)")
    ap.add_argument("--tasks", nargs="+", default=list(TASKS))
    args = ap.parse_args(argv)

    from opgen_jax.compose import compose_config
    from opgen_jax.demo.io import load_demo
    from opgen_jax.generation import hull as H
    from opgen_jax.generation.oracle import gt_renderer
    from opgen_jax.generation.stage import generation_inputs, metrics_scan, silhouette_metrics
    from opgen_jax.report.depth_signal import _with_overrides
    from opgen_jax.rundir import load_task

    print("| task | setting | near ratio | IoU near | IoU far | IoU at the inputs |")
    print("|---|---|---|---|---|---|")
    for t in args.tasks:
        run = Path(args.runs) / t
        if not (run / "demo" / "demo.zarr").exists():
            subprocess.run([sys.executable, "-m", "opgen_jax.cli", "demo", f"task={t}", f"run_dir={run}"], check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        cfg = compose_config([f"task={t}", f"run_dir={run}", "device=cpu"])
        task = load_task(cfg)
        demo = load_demo(run / "demo" / "demo.zarr")
        _, inputs, _, _, radius = generation_inputs(demo, cfg.generator)
        centre = np.asarray(task.object_center, np.float64)
        scan = metrics_scan(centre, radius, cfg.generator, demo.intrinsics)
        gt = gt_renderer(task.mesh, device="cpu")
        in_masks = np.asarray(inputs.masks) > 0
        for spec in args.settings:
            over = [] if spec == "default" else [f"generator.hull.{kv}" for kv in spec.split(",")]
            gcfg = _with_overrides(cfg, over).generator
            model = H.hull_model(inputs, gcfg.hull, device="cpu")
            # the outline as the generator returns it (view_silhouette moves it; the texture does not)
            outline_cfg = dataclasses.replace(gcfg, hull=dataclasses.replace(gcfg.hull, view_texture=False))

            def masks(cams, model=model, outline_cfg=outline_cfg, inputs=inputs):
                v = H.render_hull(model, cams, background=outline_cfg.background, device="cpu")
                return np.asarray(H.view_dependent(v, model, inputs, outline_cfg, device="cpu").masks)

            m = silhouette_metrics(masks, lambda cams, gt=gt: np.asarray(gt(cams).masks), demo, scan, centre)
            own = masks(inputs.cameras) > 0
            iou_in = float(np.mean((own & in_masks).sum((1, 2)) / np.maximum((own | in_masks).sum((1, 2)), 1)))
            print(f"| {t} | {spec} | {m['near']['area_ratio']:.3f} | {m['near']['iou']:.3f} | "
                  f"{m['far']['iou']:.3f} | {iou_in:.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
