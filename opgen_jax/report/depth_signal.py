"""How much the wrist view changes near the bottleneck, against how far the training views are from the truth.

The 1 cm criterion asks the policy to tell, from one 64x64 image, a pose 0.6 cm from the
bottleneck (close the gripper) from one 1.2-2 cm out (keep moving). This module measures, along the
dataset's own trajectories and with the ground-truth renderer:

- the **depth signal** at distance d: the mean absolute pixel difference between the true view at
  a pose d from the bottleneck and the true view at the pose inside the criterion (of the same
  trajectory) -- what moving out by d changes in the image;
- the **appearance gap** at d: the mean absolute pixel difference between the training image of the
  pose and the true view of the very same pose -- what the generated views get wrong;
- the **gap-equivalent distance**: the to-go distance at which the depth signal first exceeds the
  appearance gap near the bottleneck. A policy that judges "close enough" from the image cannot be
  trusted to resolve distances below it on true views.

    python -m opgen_jax.report.depth_signal runs/mug-op_gen [--json out.json] [--grid views.png]
    python -m opgen_jax.report.depth_signal runs/mug-op_gen --render augment.renderer=generator \
        generator.hull.view_texture=true     # the same poses, re-rendered under other options

It reads only the run's dataset, demo and task (an evaluation measurement, never fed back into the
method); it needs no policy checkpoint, so it runs wherever the dataset is.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from opgen_jax.errors import OpgenError
from opgen_jax.report.tables import markdown_table

__all__ = ["DISTANCES_CM", "REFERENCE_CM", "depth_signal", "signal_rows", "gap_parts", "main"]

DISTANCES_CM = (1.2, 1.8, 2.4, 3.0, 4.0, 5.0, 8.0, 12.0)
"""To-go distances at which the signal and the gap are measured (each trajectory's nearest pose)."""
REFERENCE_CM = 0.6
"""The reference pose: the trajectory's pose nearest this distance, inside the 1 cm criterion."""


def _episodes(episode_ends: np.ndarray):
    """(start, end) index pairs of each episode from the cumulative ends."""
    return zip(np.concatenate([[0], episode_ends[:-1]]), episode_ends, strict=True)


def _pick(d: np.ndarray, episode_ends: np.ndarray, target: float, tol: float) -> np.ndarray:
    """Per episode, the index of its pose nearest `target` m from the bottleneck, or -1 if none
    lies within `tol` of it."""
    out = np.full(len(episode_ends), -1, np.int64)
    for e, (s, t) in enumerate(_episodes(episode_ends)):
        if t <= s:
            continue
        i = int(np.argmin(np.abs(d[s:t] - target)))
        if abs(d[s + i] - target) <= tol:
            out[e] = s + i
    return out


def signal_rows(
    distances: np.ndarray,
    episode_ends: np.ndarray,
    train_images: np.ndarray,
    cam_poses: np.ndarray,
    render_true: Callable[[np.ndarray], np.ndarray],
    *,
    distances_cm=DISTANCES_CM,
    reference_cm: float = REFERENCE_CM,
    max_episodes: int = 256,
    grid: str | Path | None = None,
) -> dict:
    """The depth signal and the appearance gap, binned by to-go distance.

    Args:
      distances: `(K,)` each dataset pose's distance to the bottleneck position, m.
      episode_ends: `(E,)` cumulative episode ends.
      train_images: `(K, H, W, 3)` uint8 training images (indexable lazily, e.g. zarr).
      cam_poses: `(K, 7)` wxyz_xyz camera poses of the training images.
      render_true: `(B, 7) camera poses -> (B, H, W, 3) uint8` true views (the GT renderer).
      distances_cm: the distances to measure at.
      reference_cm: the reference distance, inside the criterion.
      max_episodes: at most this many episodes (the first ones).
      grid: optional PNG: up to 8 trajectories' training views (top row) above their true views
        (bottom row) at the reference pose, 3x enlarged.

    Returns:
      {"reference_cm", "rows": [{"d_cm", "n", "d_median_cm", "signal", "gap"}], "gap_near", "gap_parts",
       "gap_equivalent_cm"}: pixel differences on 0-255; gap_near is the gap at the reference poses
       (`gap_parts`: where in the image it arises);
      gap_equivalent_cm the first measured distance whose signal exceeds gap_near (None if none).
    """
    d = np.asarray(distances, np.float64)
    ends = np.asarray(episode_ends, np.int64)[:max_episodes]
    ref = _pick(d, ends, reference_cm / 100, tol=0.4 * reference_cm / 100)
    keep = ref >= 0
    if not keep.any():
        # e.g. `augment.num_points=2000` at the paper preset: 200 trajectories of 10 poses, 3 cm apart
        second = [np.sort(np.abs(d[a:b]))[1] for a, b in _episodes(ends) if b - a > 1]
        gap = f"{100 * float(np.median(second)):.2f} cm" if second else "unknown"
        raise OpgenError(f"depth_signal: no trajectory has a pose within {0.4 * reference_cm:.2f} cm of "
                         f"{reference_cm} cm from the bottleneck (a trajectory's second-nearest pose is a median "
                         f"{gap} out); the dataset's poses "
                         "are too sparse near the goal (raise augment.num_points) or its trajectories do not "
                         "end at the bottleneck")
    poses = np.asarray(cam_poses, np.float32)

    def true_and_train(idx):
        idx = np.asarray(idx, np.int64)
        return (np.asarray(render_true(poses[idx])).astype(np.float32),
                np.asarray(train_images[np.sort(idx)]).astype(np.float32)[np.argsort(np.argsort(idx))])

    ref_idx = ref[keep]
    true_ref, train_ref = true_and_train(ref_idx)
    gap_near = float(np.mean(np.abs(train_ref - true_ref)))
    if grid is not None:
        _write_grid(grid, train_ref[:8], true_ref[:8])
    rows = []
    for dc in distances_cm:
        at = _pick(d, ends, dc / 100, tol=max(0.15 * dc / 100, 0.002))
        ok = keep & (at >= 0)
        if not ok.any():
            continue
        true_d, train_d = true_and_train(at[ok])
        t_ref = true_ref[np.flatnonzero(ok[keep])]
        rows.append({"d_cm": float(dc), "n": int(ok.sum()), "d_median_cm": float(np.median(d[at[ok]]) * 100),
                     "signal": float(np.mean(np.abs(true_d - t_ref))),
                     "gap": float(np.mean(np.abs(train_d - true_d)))})
    eq = next((r["d_cm"] for r in rows if r["signal"] > gap_near), None)
    return {"reference_cm": float(reference_cm), "n_reference": int(keep.sum()), "gap_near": gap_near,
            "gap_parts": gap_parts(train_ref, true_ref), "gap_equivalent_cm": eq, "rows": rows}


def gap_parts(train: np.ndarray, true: np.ndarray) -> dict:
    """The mean pixel gap of `(N, H, W, 3)` segmented images (object on black) split by where it
    arises; the three parts sum to the whole gap.

    Returns:
      {"silhouette", "outline", "interior"}: the gap's share (0-255, of the whole image mean) from the
      pixels that only one of the two silhouettes covers, from the pixels both cover within one pixel
      of the true outline, and from those further inside; with `*_px`, pixels per image of each.
    """
    import cv2

    train, true = np.asarray(train, np.float32), np.asarray(true, np.float32)
    err = np.abs(train - true).mean(-1)  # (N, H, W): the per-pixel part of the mean over channels
    m_train, m_true = train.max(-1) > 0, true.max(-1) > 0
    inner = np.stack([cv2.erode(m.astype(np.uint8), np.ones((3, 3), np.uint8)) for m in m_true]) > 0
    both = m_train & m_true
    regions = {"silhouette": m_train ^ m_true, "outline": both & ~inner, "interior": both & inner}
    n_img = len(err)
    out = {k: float(err[r].sum() / err.size) for k, r in regions.items()}
    out.update({f"{k}_px": float(r.sum() / max(n_img, 1)) for k, r in regions.items()})
    return out


def _write_grid(path, top: np.ndarray, bottom: np.ndarray) -> None:
    import cv2

    sheet = np.concatenate([np.concatenate(list(top), 1), np.concatenate(list(bottom), 1)], 0)
    sheet = np.clip(sheet, 0, 255).astype(np.uint8)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), cv2.resize(sheet[..., ::-1], None, fx=3, fy=3, interpolation=cv2.INTER_NEAREST)):
        raise OpgenError(f"depth_signal: could not write {path}")


def _with_overrides(cfg, overrides):
    """`cfg` with dotted `key=value` overrides (values parsed as YAML), through dataclasses.replace."""
    import dataclasses

    import yaml

    for item in overrides:
        key, sep, raw = item.partition("=")
        if not sep:
            raise OpgenError(f"depth_signal --render: {item!r} is not key=value")
        value = yaml.safe_load(raw)
        path = key.split(".")
        objs = [cfg]
        for name in path[:-1]:
            if not hasattr(objs[-1], name):
                raise OpgenError(f"depth_signal --render: unknown key {key!r}")
            objs.append(getattr(objs[-1], name))
        if not dataclasses.is_dataclass(objs[-1]) or not hasattr(objs[-1], path[-1]):
            raise OpgenError(f"depth_signal --render: unknown key {key!r}")
        new = value
        for obj, name in zip(reversed(objs), reversed(path), strict=True):
            new = dataclasses.replace(obj, **{name: new})
        cfg = new
    return cfg


class _Rendered:
    """Training images re-rendered on demand: `[idx]` renders the dataset's cameras `idx`."""

    def __init__(self, render_fn, cam_poses, intrinsics):
        self.fn, self.poses, self.intr = render_fn, np.asarray(cam_poses, np.float32), intrinsics

    def __getitem__(self, idx):
        import jax.numpy as jnp

        from opgen_jax.geometry import Cameras

        out = self.fn(Cameras(poses=jnp.asarray(self.poses[np.asarray(idx)]), intrinsics=self.intr))
        return np.asarray(out[0] if isinstance(out, tuple) else getattr(out, "rgb", out))


def depth_signal(run_dir, *, device: str | None = None, max_episodes: int = 256, grid=None,
                 render: list[str] | None = None) -> dict:
    """`signal_rows` for a run folder: its dataset's training images against the GT renderer.

    `render`: `key=value` overrides of the run's config; the "training images" are then rendered
    afresh at the dataset's poses by the dataset renderer those options give (e.g.
    `augment.renderer=generator generator.hull.view_texture=true`), reading the run's files only."""
    from omegaconf import OmegaConf

    from opgen_jax.augment.dataset import load_dataset
    from opgen_jax.demo.io import load_demo
    from opgen_jax.geometry import Cameras
    from opgen_jax.renderers import gt_segmented_renderer
    from opgen_jax.world.tasks import get_task

    run = Path(run_dir)
    for need in ("dataset/dataset.zarr", "demo/demo.zarr", "config.yaml"):
        if not (run / need).exists():
            raise OpgenError(f"depth_signal: {run / need} is missing; run `opgen run run_dir={run}` "
                             "up to the dataset stage first")
    ds = load_dataset(run / "dataset" / "dataset.zarr")
    demo = load_demo(run / "demo" / "demo.zarr")
    tcfg = OmegaConf.to_container(OmegaConf.load(run / "config.yaml"), resolve=True)["task"]
    task = get_task(tcfg["name"], mesh_path=tcfg.get("mesh"), scale=tcfg.get("scale"))
    if device is None:
        import jax

        device = "cuda:0" if jax.default_backend() == "gpu" else "cpu"
    gt = gt_segmented_renderer(task.mesh, device)

    def render_true(poses):
        return np.asarray(gt(Cameras(poses=poses, intrinsics=demo.intrinsics)))

    images = ds.img
    if render:
        from opgen_jax.pipeline import Pipeline
        from opgen_jax.rundir import RunDir, load_config

        cfg = _with_overrides(load_config(run), render)
        pipe = Pipeline(cfg, RunDir(run), log=lambda _: None)
        images = _Rendered(pipe.render_fn(demo), ds.cam_pose, demo.intrinsics)
    d = np.linalg.norm(np.asarray(ds.eef_pose, np.float64)[:, 4:7] - np.asarray(demo.bottleneck_pose)[None, 4:7], axis=1)
    out = signal_rows(d, ds.episode_ends, images, ds.cam_pose, render_true, max_episodes=max_episodes, grid=grid)
    out["run"] = run.name
    out["render"] = list(render or [])
    return out


def _table(res: dict) -> str:
    rows = [(f"{r['d_cm']:.1f}", r["n"], f"{r['d_median_cm']:.2f}", f"{r['signal']:.2f}", f"{r['gap']:.2f}",
             "✓" if r["signal"] > res["gap_near"] else "") for r in res["rows"]]
    head = ("to-go (cm)", "trajectories", "median to-go (cm)", f"signal: true(d) vs true({res['reference_cm']} cm)",
            "gap: training vs true view", "signal > near gap")
    eq = res["gap_equivalent_cm"]
    parts = res.get("gap_parts")
    split = "" if not parts else (
        f" Of it: {parts['silhouette']:.2f} where only one silhouette covers ({parts['silhouette_px']:.0f} px per view), "
        f"{parts['outline']:.2f} at the true outline ({parts['outline_px']:.0f} px), "
        f"{parts['interior']:.2f} inside ({parts['interior_px']:.0f} px).")
    return (markdown_table(head, rows) + f"\n\nNear gap (at {res['reference_cm']} cm): {res['gap_near']:.2f}/255. "
            + (f"Gap-equivalent distance: {eq:.1f} cm." if eq is not None else "The signal never exceeds it.") + split)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir")
    p.add_argument("--json", default=None, help="also write the numbers here")
    p.add_argument("--max-episodes", type=int, default=256)
    p.add_argument("--grid", default=None, help="PNG: training views above true views at the reference poses")
    p.add_argument("--render", nargs="*", default=None, metavar="KEY=VALUE",
                   help="re-render the training views at the same poses under these config overrides")
    a = p.parse_args(argv)
    try:
        res = depth_signal(a.run_dir, max_episodes=a.max_episodes, grid=a.grid, render=a.render)
    except OpgenError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(_table(res))
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
