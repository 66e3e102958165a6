"""The generation stage: demo -> input frames -> spiral queries -> generator -> views + metrics."""

from __future__ import annotations

import json
import time
from pathlib import Path

import jax
import numpy as np
from tqdm.auto import tqdm

from opgen_jax.demo import Demo
from opgen_jax.errors import ConfigError
from opgen_jax.generation.centre import demo_object_center
from opgen_jax.generation.config import GenerationConfig
from opgen_jax.generation.metrics import (
    NEAR_DISTANCES_M,
    near_bottleneck_poses,
    silhouette_summary,
    view_metrics,
)
from opgen_jax.generation.oracle import gt_renderer
from opgen_jax.generation.protocol import Generator, composite, nearest_views
from opgen_jax.generation.registry import get_generator
from opgen_jax.generation.select import input_views, select_input_frames
from opgen_jax.generation.spiral import mean_azimuth_deg, ring_scan, spiral_queries
from opgen_jax.geometry import Cameras, Views
from opgen_jax.io import atomic_path, write_json
from opgen_jax.mesh import chamfer_distance

__all__ = [
    "run_generation",
    "generation_inputs",
    "uses_depth",
    "READS_TRUTH",
    "generator_task",
    "save_views",
    "load_views",
    "nerf_available",
    "fit_nerf",
    "render_nerf",
    "metrics_scan",
    "render_for_metrics",
    "eef_cameras",
    "near_bottleneck_cameras",
    "silhouette_metrics",
]

EVALUATION_NOTE = ("evaluation only: these numbers compare the method's output with the true object "
                   "after the fact; nothing here is fed back into any method")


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

    return fit(views, _nerf_cfg_for(nerf_cfg, center), key, progress=True)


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
    center: np.ndarray, cfg: GenerationConfig, nerf_cfg=None, *, scan_center: np.ndarray | None = None,
) -> tuple[Views, object]:
    """Renders the generated object along `scan`.

    Args:
      renderer: "nerf" (fit a field to `views`, render it) or "direct" (a generator that works at
        any pose renders the scan poses itself; one tied to its own views answers with the view
        nearest in direction).
      gen, views, inputs: the generator, its output, its input.
      center: the method's object centre (the field's box, when `nerf_cfg` leaves it at 0).
      scan_center: the centre the scan looks at (nearest-view matching), default `center`.

    Returns:
      (rendered views, the fitted field or None).
    """
    if renderer == "nerf":
        field = fit_nerf(views, nerf_cfg, key, center)
        return render_nerf(field, scan, cfg.background), field
    if gen.any_pose:
        return gen.generate(inputs, scan, key), None
    return nearest_views(views, scan, center if scan_center is None else scan_center), None


def eef_cameras(eef_poses: np.ndarray, T_eef_cam: np.ndarray, intrinsics) -> Cameras:
    """The wrist cameras `T_world_cam = T_world_eef @ T_eef_cam` of EEF poses `(P, 7)`."""
    import jaxlie

    with jax.enable_x64(True):
        T = jaxlie.SE3(np.asarray(eef_poses, np.float64)) @ jaxlie.SE3(np.asarray(T_eef_cam, np.float64))
        poses = np.asarray(T.wxyz_xyz, np.float64)
    return Cameras(poses=poses.astype(np.float32), intrinsics=intrinsics)


def near_bottleneck_cameras(demo: Demo, distances_m=NEAR_DISTANCES_M, lateral_m: float = 0.005):
    """The wrist cameras of `near_bottleneck_poses` around the demo's bottleneck, and each probe's
    index into `distances_m`."""
    eef, which = near_bottleneck_poses(np.asarray(demo.bottleneck_pose), distances_m, lateral_m)
    return eef_cameras(eef, demo.T_eef_cam, demo.intrinsics), which


def silhouette_metrics(render_masks, gt_masks_fn, demo: Demo, scan: Cameras, scan_center: np.ndarray,
                       n_bins: int = 8, distances_m=NEAR_DISTANCES_M, near_max_m: float = 0.03) -> dict:
    """Silhouette agreement of a renderer with the true object where the policy decides (near the
    bottleneck) and around the object (the GT scan): an evaluation measurement.

    Args:
      render_masks: `cameras -> (N, H, W) bool` object masks of the renderer under test (the
        dataset's renderer: the fitted field, its mesh, or the generator).
      gt_masks_fn: `cameras -> (N, H, W) bool` masks of the true object (GT renderer).
      demo: the demonstration (its bottleneck pose, calibration and intrinsics).
      scan: the far cameras around the object; `scan_center` the point they look at.
      n_bins: azimuth bins of the far scan, bin 0 centred on the demo's side.
      distances_m: near probes' distances back from the bottleneck (m); those up to `near_max_m`
        make the `near` summary.

    Returns:
      dict: `near` (`silhouette_summary` over the probes within `near_max_m`, with
      `area_ratio_by_distance_m` / `iou_by_distance_m` over every distance), `far` (over the scan,
      with `*_by_azimuth_deg`, bin centres relative to the demo's azimuth).
    """
    from opgen_jax.generation.metrics import azimuth_bins
    from opgen_jax.generation.spiral import azimuth_deg, mean_azimuth_deg

    cams, which = near_bottleneck_cameras(demo, distances_m)
    pred, gt = np.asarray(render_masks(cams), bool), np.asarray(gt_masks_fn(cams), bool)
    close = np.asarray(distances_m)[which] <= near_max_m + 1e-9
    near = silhouette_summary(pred[close], gt[close])
    by_d = silhouette_summary(pred, gt, which, distances_m, "distance_m")
    near.update({k: v for k, v in by_d.items() if "by_distance" in k or k == "distance_m"}, max_distance_m=near_max_m)
    demo_az = mean_azimuth_deg(np.asarray(demo.cam_poses[demo.motion_slice]), scan_center)
    bins, edges = azimuth_bins(azimuth_deg(np.asarray(scan.poses), scan_center) - demo_az, n_bins)
    far = silhouette_summary(np.asarray(render_masks(scan), bool), np.asarray(gt_masks_fn(scan), bool), bins,
                             edges[:-1] + 0.5 * (360.0 / n_bins), "azimuth_deg")
    return {"near": near, "far": far, "note": EVALUATION_NOTE}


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


# The only generators handed the true object (the task): the oracle's GT renders and the UB's
# full scan. Every other generator is built without it, so it cannot read it.
READS_TRUTH = ("oracle", "scan")


def generator_task(name: str, task):
    """`task` for the generators that read the true object (`READS_TRUTH`), else None."""
    return task if name in READS_TRUTH else None


def uses_depth(cfg: GenerationConfig) -> bool:
    """Whether the configured generator is given the demo's depth: `pcd` (OP-PCD, RGB-D as in the
    paper) and `hull` with its documented option `hull.use_depth`; every other generator gets RGB,
    masks and poses only."""
    return cfg.generator == "pcd" or (cfg.generator == "hull" and bool(cfg.hull.use_depth))


def generation_inputs(demo: Demo, cfg: GenerationConfig):
    """The generator's inputs and queries for a demo (paper §III-C), from the demo alone.

    The object centre is estimated from the demo's masks and camera poses (`demo_object_center`),
    never read from the demo's `object_center` attribute; the inputs carry depth only for the
    generators that `uses_depth`.

    Returns:
      `(idx, inputs, queries, demo_azimuth_deg, radius)`: the sampled motion-phase frame indices,
      their views, the spiral of query cameras around the estimated object centre (starting at
      the demo's azimuth, at `cfg.radius` or the inputs' median distance), the demo's mean azimuth
      and that radius.
    """
    center = demo_object_center(demo)
    idx = select_input_frames(demo, cfg.n_inputs)
    inputs = input_views(demo, idx)
    if not uses_depth(cfg):
        inputs = Views(images=inputs.images, masks=inputs.masks, cameras=inputs.cameras, depth=None)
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
      task: the task: the true object, handed only to the generators that read it (`READS_TRUTH`:
        oracle, scan) and, after the views are made, to the evaluation metrics (GT renders).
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
    center = demo_object_center(demo)  # the method's estimate; the true centre stays unread
    idx, inputs, queries, demo_az, radius = generation_inputs(demo, cfg)
    gen = get_generator(cfg.generator, cfg, task=generator_task(cfg.generator, task), device=device)
    t0 = time.perf_counter()
    with tqdm(total=len(queries), desc=f"{cfg.generator} views", unit="view", leave=False) as bar:
        views = gen.generate(inputs, queries, k_gen)  # one batched call: the bar says what runs, then its rate
        bar.update(len(queries))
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

        hull_mesh = hull_model(inputs, cfg.hull, device=device).mesh  # the generator's own (memoised) model
        with atomic_path(out_dir / "hull_mesh.obj") as tmp:
            hull_mesh.export(str(tmp), file_type="obj")
        paths["hull_mesh"] = str(out_dir / "hull_mesh.obj")
        result["hull_watertight"] = bool(hull_mesh.is_watertight)
        result["hull_chamfer_m"] = chamfer_distance(hull_mesh, task.mesh)

    renderer = cfg.metrics_renderer
    if renderer == "auto":
        renderer = "nerf" if nerf_available() else "direct"
    if renderer == "nerf" and not nerf_available():
        raise ConfigError("generation.metrics_renderer='nerf' but opgen_jax.nerf is not available; use 'direct'")
    metrics, field = None, None
    if renderer != "none":
        # evaluation: the GT scan looks at the true centre (the method's field keeps its own box)
        true_center = np.asarray(task.object_center, np.float64)
        eval_az = mean_azimuth_deg(np.asarray(inputs.cameras.poses), true_center)
        scan = metrics_scan(true_center, radius, cfg, demo.intrinsics)
        render_gt = gt_renderer(task.mesh, device=device)
        gt = render_gt(scan)
        t0 = time.perf_counter()
        pred, field = render_for_metrics(renderer, gen, views, inputs, scan, k_fit, center, cfg, nerf_cfg,
                                         scan_center=true_center)
        timings["metrics_render_s"] = time.perf_counter() - t0
        bg = cfg.background
        metrics = view_metrics(composite(pred.images, pred.masks, bg), composite(gt.images, gt.masks, bg),
                               np.asarray(scan.poses), true_center, eval_az, cfg.n_azimuth_bins,
                               pred_masks=np.asarray(pred.masks), gt_masks=np.asarray(gt.masks))
        metrics.update(generator=cfg.generator, renderer=renderer, demo_azimuth_deg=eval_az,
                       estimated_center=center.tolist(), center_error_m=float(np.linalg.norm(center - true_center)),
                       note=EVALUATION_NOTE)
        if cfg.generator in ("hull", "pcd", "oracle"):  # the generator's own views where the policy decides
            def gen_masks(cams):
                return np.asarray(gen.generate(inputs, cams, k_gen).masks)

            metrics["near_bottleneck_generator"] = silhouette_metrics(
                gen_masks, lambda cams: np.asarray(render_gt(cams).masks), demo, scan, true_center,
                cfg.n_azimuth_bins)["near"]
        for k in ("hull_watertight", "hull_chamfer_m"):
            if k in result:
                metrics[k] = result[k]
        write_json(metrics, out_dir / "metrics.json")
        paths["metrics"] = str(out_dir / "metrics.json")
    result.update(metrics=metrics, timings=timings, paths=paths)
    result.update(views=views, inputs=inputs, field=field, hull_mesh=hull_mesh)
    return result
