"""The generation stage: demo -> input frames -> spiral queries -> generator -> views + metrics."""

from __future__ import annotations

import json
import time
from pathlib import Path

import jax
import numpy as np

from opgen_jax.demo import Demo
from opgen_jax.errors import ConfigError
from opgen_jax.generation.config import GenerationConfig
from opgen_jax.generation.metrics import chamfer, view_metrics
from opgen_jax.generation.oracle import gt_renderer
from opgen_jax.generation.protocol import Generator, composite, nearest_views
from opgen_jax.generation.registry import get_generator
from opgen_jax.generation.select import input_views, select_input_frames
from opgen_jax.generation.spiral import mean_azimuth_deg, ring_scan, spiral_queries
from opgen_jax.geometry import Cameras, Views
from opgen_jax.io import atomic_path, write_json

__all__ = [
    "run_generation",
    "generation_inputs",
    "save_views",
    "load_views",
    "nerf_available",
    "fit_nerf",
    "render_nerf",
    "metrics_scan",
    "render_for_metrics",
]


def nerf_available() -> bool:
    """Whether `opgen_jax.nerf` provides `fit` and `render` (it may be absent in a partial checkout)."""
    try:
        from opgen_jax.nerf import fit, render  # noqa: F401
    except ImportError:
        return False
    return True


def _nerf_cfg_for(nerf_cfg, center: np.ndarray):
    from opgen_jax.nerf import NerfConfig

    nerf_cfg = nerf_cfg if nerf_cfg is not None else NerfConfig()
    if tuple(nerf_cfg.center) == (0.0, 0.0, 0.0):  # the default box: move it onto the object
        nerf_cfg = nerf_cfg.replace(center=tuple(float(c) for c in center))
    return nerf_cfg


def fit_nerf(views: Views, nerf_cfg, key: jax.Array, center: np.ndarray):
    """Fits the radiance field to the generated views (the box is centred on the object when
    `nerf_cfg.center` is left at the origin). Returns the `Field`."""
    from opgen_jax.nerf import fit

    return fit(views, _nerf_cfg_for(nerf_cfg, center), key, progress=False)


def render_nerf(field, cameras: Cameras, background=(1.0, 1.0, 1.0)) -> Views:
    """Renders a field as uint8 `Views`, re-composited over `background` (mask = alpha >= 0.5)."""
    from opgen_jax.nerf import render, to_uint8

    rgb, depth, alpha = render(field, cameras)
    rgb, alpha = np.asarray(rgb, np.float64), np.asarray(alpha, np.float64)[..., None]
    # the field composites over its own background; swap it for ours exactly
    rgb = rgb + (np.asarray(background) - np.asarray(field.cfg.background)) * (1.0 - alpha)
    return Views(images=to_uint8(rgb), masks=alpha[..., 0] >= 0.5, cameras=cameras, depth=np.asarray(depth))


def metrics_scan(center: np.ndarray, radius: float, cfg: GenerationConfig, intrinsics) -> Cameras:
    """The GT evaluation scan: `metric_rings` x `metric_per_ring` cameras over the spiral's
    elevation range, at the spiral's radius."""
    return ring_scan(center, radius, n_rings=cfg.metric_rings, per_ring=cfg.metric_per_ring,
                     elevation_deg=(cfg.min_elevation_deg, cfg.max_elevation_deg), intrinsics=intrinsics)


def render_for_metrics(
    renderer: str, gen: Generator, views: Views, inputs: Views, scan: Cameras, key: jax.Array,
    center: np.ndarray, cfg: GenerationConfig, nerf_cfg=None,
) -> tuple[Views, object]:
    """Renders the generated object along `scan`.

    Args:
      renderer: "nerf" (fit a field to `views`, render it) or "direct" (a generator that works at
        any pose renders the scan poses itself; one tied to its own views answers with the view
        nearest in direction).
      gen, views, inputs: the generator, its output, its input.

    Returns:
      (rendered views, the fitted field or None).
    """
    if renderer == "nerf":
        field = fit_nerf(views, nerf_cfg, key, center)
        return render_nerf(field, scan, cfg.background), field
    if gen.any_pose:
        return gen.generate(inputs, scan, key), None
    return nearest_views(views, scan, center), None


def save_views(views: Views, path: str | Path, **extra) -> Path:
    """Writes views as one npz (images, masks, poses, intrinsics JSON, depth when present), atomically."""
    arrays = {
        "images": np.asarray(views.images, np.uint8),
        "masks": np.asarray(views.masks, bool),
        "poses": np.asarray(views.cameras.poses, np.float32),
        "intrinsics": np.array(json.dumps(views.cameras.intrinsics.to_dict())),
    }
    if views.depth is not None:
        arrays["depth"] = np.asarray(views.depth, np.float32)
    arrays.update({k: np.asarray(v) for k, v in extra.items()})
    path = Path(path)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)
    return path


def load_views(path: str | Path) -> Views:
    """Reads `save_views` output."""
    from opgen_jax.geometry import Intrinsics

    with np.load(path, allow_pickle=False) as z:
        intr = Intrinsics.from_dict(json.loads(str(z["intrinsics"])))
        depth = z["depth"] if "depth" in z.files else None
        return Views(images=z["images"], masks=z["masks"], cameras=Cameras(poses=z["poses"], intrinsics=intr), depth=depth)


def generation_inputs(demo: Demo, cfg: GenerationConfig):
    """The generator's inputs and queries for a demo (paper §III-C).

    Returns:
      `(idx, inputs, queries, demo_azimuth_deg, radius)`: the sampled motion-phase frame indices,
      their views, the spiral of query cameras around the object centre (starting at the demo's
      azimuth, at `cfg.radius` or the inputs' median distance), the demo's mean azimuth and that
      radius.
    """
    center = np.asarray(demo.object_center, np.float64)
    idx = select_input_frames(demo, cfg.n_inputs)
    inputs = input_views(demo, idx)
    demo_az = mean_azimuth_deg(np.asarray(inputs.cameras.poses), center)
    cam_dist = np.linalg.norm(np.asarray(inputs.cameras.poses, np.float64)[:, 4:7] - center, axis=1)
    radius = float(cfg.radius) if cfg.radius is not None else float(np.median(cam_dist))
    queries = spiral_queries(center, radius, cfg.n_queries, turns=cfg.spiral_turns,
                             min_elevation=cfg.min_elevation_deg, max_elevation=cfg.max_elevation_deg,
                             start_azimuth=demo_az, intrinsics=demo.intrinsics)
    return idx, inputs, queries, demo_az, radius


def run_generation(
    demo: Demo,
    task,
    cfg: GenerationConfig,
    key: jax.Array,
    out_dir: str | Path,
    *,
    nerf_cfg=None,
    device: str | None = None,
) -> dict:
    """Runs the generation stage and writes `out_dir/views.npz` and `out_dir/metrics.json`.

    Args:
      demo: the demonstration (its motion-phase frames are the inputs).
      task: the task (the true object, for the oracle/scan generators and the GT metrics scan).
      cfg: generation options.
      key: randomness (generator, field fit).
      out_dir: the run's `generation/` folder.
      nerf_cfg: `NerfConfig` of the metrics field (nerf renderer); None = its defaults.
      device: warp device of the renderers.

    Returns:
      dict: `generator`, `input_indices`, `n_views`, `demo_azimuth_deg`, `radius`, `metrics`
      (as in metrics.json, or None), `timings` (seconds), `paths`, and the in-memory `views`,
      `inputs`, `field` (the fitted field or None) and `hull_mesh` (hull only) for later stages.
    """
    cfg.validate()
    out_dir = Path(out_dir)
    k_gen, k_fit = jax.random.split(key)
    timings = {}
    center = np.asarray(demo.object_center, np.float64)
    idx, inputs, queries, demo_az, radius = generation_inputs(demo, cfg)
    gen = get_generator(cfg.generator, cfg, task=task, device=device)
    t0 = time.perf_counter()
    views = gen.generate(inputs, queries, k_gen)
    timings["generate_s"] = time.perf_counter() - t0
    paths = {"views": str(save_views(views, out_dir / "views.npz", input_indices=idx))}

    result = {
        "generator": cfg.generator,
        "input_indices": idx.tolist(),
        "n_views": len(views),
        "demo_azimuth_deg": demo_az,
        "radius": radius,
    }
    hull_mesh = None
    if cfg.generator == "hull":
        from opgen_jax.generation.hull import hull_model

        hull_mesh = hull_model(inputs, cfg.hull, center=center, device=device).mesh
        with atomic_path(out_dir / "hull_mesh.obj") as tmp:
            hull_mesh.export(str(tmp), file_type="obj")
        paths["hull_mesh"] = str(out_dir / "hull_mesh.obj")
        result["hull_watertight"] = bool(hull_mesh.is_watertight)
        result["hull_chamfer_m"] = chamfer(hull_mesh, task.mesh)

    renderer = cfg.metrics_renderer
    if renderer == "auto":
        renderer = "nerf" if nerf_available() else "direct"
    if renderer == "nerf" and not nerf_available():
        raise ConfigError("generation.metrics_renderer='nerf' but opgen_jax.nerf is not available; use 'direct'")
    metrics, field = None, None
    if renderer != "none":
        scan = metrics_scan(center, radius, cfg, demo.intrinsics)
        gt = gt_renderer(task.mesh, device=device)(scan)
        t0 = time.perf_counter()
        pred, field = render_for_metrics(renderer, gen, views, inputs, scan, k_fit, center, cfg, nerf_cfg)
        timings["metrics_render_s"] = time.perf_counter() - t0
        bg = cfg.background
        metrics = view_metrics(composite(pred.images, pred.masks, bg), composite(gt.images, gt.masks, bg),
                               np.asarray(scan.poses), center, demo_az, cfg.n_azimuth_bins,
                               pred_masks=np.asarray(pred.masks), gt_masks=np.asarray(gt.masks))
        metrics.update(generator=cfg.generator, renderer=renderer, demo_azimuth_deg=demo_az)
        for k in ("hull_watertight", "hull_chamfer_m"):
            if k in result:
                metrics[k] = result[k]
        write_json(metrics, out_dir / "metrics.json")
        paths["metrics"] = str(out_dir / "metrics.json")
    result.update(metrics=metrics, timings=timings, paths=paths)
    result.update(views=views, inputs=inputs, field=field, hull_mesh=hull_mesh)
    return result
