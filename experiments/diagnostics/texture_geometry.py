"""How much of `hull_tex`'s appearance gap is the hull's geometry? The same view texture (the input
frames' pixels, weighted by viewing angle) carried through the hull and through the true object.

    python experiments/diagnostics/texture_geometry.py runs/mug-hull_tex [--json out.json] [--md out.md]
    python experiments/diagnostics/texture_geometry.py --from-json out.json [--md out.md]   # the table only

At the dataset's own poses near the bottleneck (`opgen_jax.report.depth_signal`), against the GT
renderer, it measures the near gap and its parts (silhouette / outline / interior) for three
renderers of the training views:

- `hull`: the rung as it is: the hull's silhouette and its depth (both for the views and for the
  inputs' visibility test);
- `hull + view silhouette (s deg)`: the method's own option `generator.hull.view_silhouette`: the
  `hull` rung's outline moved to where the input masks put it, weighted by viewing angle with width
  s (`--silhouette-sigmas`; default the run's `view_silhouette_sigma_deg`). Reads no truth;
- `true silhouette`: the `hull` images cut to, and filled out to, the true object's mask;
- `true depth`: the texture carried through the true object's depth and masks, at the views and at
  the inputs; where no input sees a point, the hull's own colour of the nearest hull pixel.

This is a diagnostic that READS THE TRUE OBJECT (its depth and masks) to bound what better geometry
could buy; it is never part of a method.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np


def renderers(run: Path, silhouette_sigmas=()):
    from opgen_jax.demo import segment_object
    from opgen_jax.generation.hull import hull_model, render_hull, view_dependent
    from opgen_jax.generation.stage import generation_inputs
    from opgen_jax.generation.view_texture import fill_off_mask, view_textured
    from opgen_jax.pipeline import Pipeline
    from opgen_jax.rundir import RunDir, load_config
    from opgen_jax.world.render import build_scene, render

    cfg = load_config(run)
    pipe = Pipeline(cfg, RunDir(run), log=lambda _: None)
    demo = pipe.demo()
    hc = cfg.generator.hull
    inputs = generation_inputs(demo, cfg.generator)[1]
    model = hull_model(inputs, hc, device="cpu")
    true_scene = build_scene(pipe.task.mesh, table=False, device="cpu")
    kw = dict(sigma_deg=hc.view_sigma_deg, max_deg=hc.view_max_deg, depth_tol=hc.visibility_tol * model.voxel,
              erode_px=hc.view_erode_px)
    hull_at_inputs = np.asarray(render_hull(model, inputs.cameras, device="cpu").depth)
    true_at_inputs = np.asarray(render(true_scene, inputs.cameras, shadows=False).depth)

    def hull_tex(cams):
        v = render_hull(model, cams, background=cfg.generator.background, device="cpu")
        return v, view_textured(v, inputs, hull_at_inputs, **kw)

    def r_hull_silhouette(sigma):  # the method's own option: the outline from the input masks (no truth)
        gcfg = dataclasses.replace(cfg.generator, hull=dataclasses.replace(
            hc, view_texture=True, view_silhouette=True, view_silhouette_sigma_deg=sigma))

        def fn(cams):
            v = render_hull(model, cams, background=gcfg.background, device="cpu")
            v = view_dependent(v, model, inputs, gcfg, device="cpu")
            return segment_object(np.asarray(v.images), np.asarray(v.masks))
        return fn

    def true_mask(cams):
        return np.asarray(render(true_scene, cams, shadows=False).to_views(cams).masks, bool)

    def fill_to(images, from_mask, to_mask):
        """`images` on `to_mask`, each pixel outside `from_mask` given its nearest `from_mask` pixel's colour."""
        return segment_object(fill_off_mask(images, from_mask), to_mask)

    def r_hull(cams):
        v, img = hull_tex(cams)
        return segment_object(img, np.asarray(v.masks))

    def r_true_silhouette(cams):
        v, img = hull_tex(cams)
        return fill_to(img, np.asarray(v.masks, bool), true_mask(cams))

    def r_true_depth(cams):
        hv = render_hull(model, cams, background=cfg.generator.background, device="cpu")
        tv = render(true_scene, cams, shadows=False).to_views(cams)
        m = np.asarray(tv.masks, bool)
        own = fill_to(np.asarray(hv.images), np.asarray(hv.masks, bool), m)  # the hull's colours, on the true mask
        v = dataclasses.replace(tv, images=own)
        return segment_object(view_textured(v, inputs, true_at_inputs, **kw), m)

    sil = {f"hull + view silhouette ({s:g} deg)": r_hull_silhouette(s)
           for s in (silhouette_sigmas or [hc.view_silhouette_sigma_deg])}
    return pipe, demo, {"hull": r_hull, **sil, "true silhouette": r_true_silhouette, "true depth": r_true_depth}


def table(out: dict) -> str:
    """The markdown table of `out` (the `--json` file's content): one row per renderer, the near gap
    and its parts, then the gap at each distance of the signal's rows beside the true signal there."""
    first = next(iter(out.values()))
    ds = [r["d_cm"] for r in first["rows"]]
    head = ["training views rendered by", "near gap (/255)", "silhouette", "outline", "interior",
            "silhouette px", *[f"gap at {d:g} cm" for d in ds]]
    lines = ["| " + " | ".join(head) + " |", "| :--- |" + " ---: |" * (len(head) - 1)]
    for name, res in out.items():
        g = res["gap_parts"]
        cells = [name, f"{res['gap_near']:.2f}", f"{g['silhouette']:.2f}", f"{g['outline']:.2f}", f"{g['interior']:.2f}",
                 f"{g['silhouette_px']:.0f}", *[f"{r['gap']:.2f}" for r in res["rows"]]]
        lines.append("| " + " | ".join(cells) + " |")
    sig = ["true view's signal", "", "", "", "", "", *[f"{r['signal']:.2f}" for r in first["rows"]]]
    lines.append("| " + " | ".join(sig) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", nargs="?")
    p.add_argument("--json", default=None)
    p.add_argument("--max-episodes", type=int, default=256)
    p.add_argument("--silhouette-sigmas", type=float, nargs="*", default=(),
                   help="angular widths (deg) of generator.hull.view_silhouette to try (default: the run's)")
    p.add_argument("--md", default=None, help="also write the markdown table here")
    p.add_argument("--from-json", default=None, help="only rebuild the table from this --json file")
    a = p.parse_args()
    if a.from_json:
        text = table(json.loads(Path(a.from_json).read_text()))
        Path(a.md).write_text(text) if a.md else print(text, end="")
        return
    from opgen_jax.augment.dataset import load_dataset
    from opgen_jax.geometry import Cameras
    from opgen_jax.renderers import gt_segmented_renderer
    from opgen_jax.report.depth_signal import _Rendered, signal_rows

    run = Path(a.run_dir)
    pipe, demo, fns = renderers(run, a.silhouette_sigmas)
    ds = load_dataset(run / "dataset" / "dataset.zarr")
    gt = gt_segmented_renderer(pipe.task.mesh, "cpu")
    d = np.linalg.norm(np.asarray(ds.eef_pose, np.float64)[:, 4:7] - np.asarray(demo.bottleneck_pose)[None, 4:7], axis=1)
    out = {}
    for name, fn in fns.items():
        res = signal_rows(d, ds.episode_ends, _Rendered(fn, ds.cam_pose, demo.intrinsics), ds.cam_pose,
                          lambda poses: np.asarray(gt(Cameras(poses=poses, intrinsics=demo.intrinsics))),
                          max_episodes=a.max_episodes)
        out[name] = res
        g = res["gap_parts"]
        print(f"{name:>30}: near gap {res['gap_near']:.2f}/255 = silhouette {g['silhouette']:.2f} "
              f"({g['silhouette_px']:.0f} px) + outline {g['outline']:.2f} + interior {g['interior']:.2f}; "
              f"signal at 1.2 cm {res['rows'][0]['signal']:.2f}", flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1))
    if a.md:
        Path(a.md).write_text(table(out))


if __name__ == "__main__":
    main()
