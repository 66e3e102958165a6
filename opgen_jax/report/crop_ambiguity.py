"""What the policy's random crop hides: a sideways miss at the bottleneck against a shifted crop.

The policy trains on a uniformly placed `crop_size` crop of each image and is evaluated on the
centre crop (`opgen_jax.policy.data`, diffusion_policy's convention). A crop placed `o` px off the
centre shows the view shifted by `o` px, which is what a camera moved sideways by about `o * Z / fx`
shows of an object `Z` metres away. At the bottleneck the wrist camera is some 20 cm from the
object, so the 58-of-64 crop's +-3 px stand for more than a centimetre sideways: the training set
teaches the policy that the views of poses more than 1 cm apart carry the same label.

This module measures that with the ground-truth renderer, at the task's bottleneck pose (no run,
dataset or policy needed). For each sideways offset `d` of the EEF (in the camera's image plane,
orientation kept, `n_dirs` directions):

- **signal**: the mean absolute pixel difference (0-255) between the centre crops of the true view at
  the offset and at the bottleneck: what the miss changes in what the evaluated policy sees;
- **after crop**: the same difference against the nearest of the training crops of the
  bottleneck's view (every placement the random crop can draw): what is left of that change once
  the training's crop jitter is allowed for;
- **hidden**: `1 - after / signal`, the share of the miss's signal that some training crop of
  the bottleneck's own view reproduces, and the crop shift that does it (against the pinhole's
  `fx * d / Z`).

    python -m opgen_jax.report.crop_ambiguity --task mug [--crop 58] [--json out.json] [--grid g.png]
    python -m opgen_jax.report.crop_ambiguity --task all --json out.json

It reads the true object (an evaluation measurement, never fed back into the method).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from opgen_jax.errors import OpgenError
from opgen_jax.report.tables import markdown_table

__all__ = ["OFFSETS_CM", "crop_match", "crop_ambiguity", "main"]

OFFSETS_CM = (0.25, 0.5, 1.0, 1.5, 2.0, 3.0)
"""Sideways EEF offsets at the bottleneck (cm)."""


def _crop(img: np.ndarray, y: int, x: int, size: int) -> np.ndarray:
    return img[..., y:y + size, x:x + size, :]


def crop_match(ref: np.ndarray, views: np.ndarray, crop: int) -> dict:
    """Each view's centre crop against the centre crop and against every training crop of `ref`.

    Args:
      ref: `(H, W, C)` image whose crops the policy trained on.
      views: `(N, H, W, C)` images the policy is evaluated on (centre crop).
      crop: the crop side (`policy.crop_size`); `crop == H` is no crop.

    Returns:
      dict of `(N,)` arrays: `signal` (mean |centre(view) - centre(ref)|), `after` (the minimum of
      mean |centre(view) - crop_o(ref)| over the crop placements `o` that `random_crop` draws), and
      `shift` (`(N, 2)`: the best placement's (dy, dx) from the centre, in px).
    """
    ref = np.asarray(ref, np.float32)
    views = np.asarray(views, np.float32)
    h, w = ref.shape[:2]
    if views.ndim != 4 or views.shape[1:] != ref.shape:
        raise OpgenError(f"crop_match: views must be (N, {h}, {w}, {ref.shape[2]}), got {views.shape}")
    if not 0 < crop <= min(h, w):
        raise OpgenError(f"crop_match: crop {crop} must be in (0, {min(h, w)}]")
    cy, cx = (h - crop) // 2, (w - crop) // 2  # center_crop's placement
    centre = _crop(views, cy, cx, crop)
    signal = np.abs(centre - _crop(ref, cy, cx, crop)[None]).mean(axis=(1, 2, 3))
    best = np.full(len(views), np.inf, np.float32)
    shift = np.zeros((len(views), 2), np.int64)
    for y in range(h - crop + 1):  # random_crop: y, x uniform in [0, H - crop]
        for x in range(w - crop + 1):
            e = np.abs(centre - _crop(ref, y, x, crop)[None]).mean(axis=(1, 2, 3))
            better = e < best
            best[better] = e[better]
            shift[better] = (y - cy, x - cx)
    return {"signal": signal, "after": best, "shift": shift}


def crop_ambiguity(task_name: str, *, crop: int = 58, image_size: int = 64, fov_deg: float = 70.0,
                   offsets_cm=OFFSETS_CM, n_dirs: int = 8, device: str = "cpu", grid=None) -> dict:
    """`crop_match` at the task's bottleneck: true views of sideways-offset EEF poses against the
    training crops of the bottleneck's true view (the defaults are the paper preset's camera)."""
    import jax.numpy as jnp
    import jaxlie

    from opgen_jax.augment.stage import camera_poses
    from opgen_jax.demo import SEGMENT_BACKGROUND
    from opgen_jax.geometry import Cameras, Intrinsics
    from opgen_jax.renderers import gt_segmented_renderer
    from opgen_jax.world.task import default_T_eef_cam
    from opgen_jax.world.tasks import get_task
    from opgen_jax.world.tasks.registry import TASK_NAMES

    if task_name not in TASK_NAMES:
        raise OpgenError(f"crop_ambiguity: unknown task {task_name!r}; choose one of {', '.join(TASK_NAMES)}")
    if n_dirs < 1 or not offsets_cm or min(offsets_cm) <= 0:
        raise OpgenError("crop_ambiguity: needs n_dirs >= 1 and positive offsets")
    task = get_task(task_name)
    intr = Intrinsics.from_fov(fov_deg, image_size, image_size)
    cam0 = camera_poses(np.asarray(task.bottleneck)[None], default_T_eef_cam())[0].astype(np.float64)
    R = np.asarray(jaxlie.SO3(jnp.asarray(cam0[:4].astype(np.float32))).as_matrix(), np.float64)
    # the object's depth along the optical axis (camera z), for the pinhole's px per cm
    z = float((np.asarray(task.object_center, np.float64) - cam0[4:]) @ R[:, 2])
    ang = 2 * np.pi * np.arange(n_dirs) / n_dirs
    dirs = np.cos(ang)[:, None] * R[:, 0] + np.sin(ang)[:, None] * R[:, 1]  # in the image plane
    offs = np.repeat(np.asarray(offsets_cm, np.float64), n_dirs) / 100.0
    cams = np.repeat(cam0[None], len(offs) + 1, axis=0)
    cams[1:, 4:] += offs[:, None] * np.tile(dirs, (len(offsets_cm), 1))  # the EEF moved, so the camera
    gt = gt_segmented_renderer(task.mesh, device)
    img = np.asarray(gt(Cameras(poses=jnp.asarray(cams.astype(np.float32)), intrinsics=intr)))  # uint8
    m = crop_match(img[0], img[1:], crop)
    rows = []
    for k, d in enumerate(offsets_cm):
        sl = slice(k * n_dirs, (k + 1) * n_dirs)
        sig, aft = m["signal"][sl], m["after"][sl]
        hidden = np.where(sig > 0, 1.0 - aft / np.maximum(sig, 1e-9), 0.0)
        rows.append({"d_cm": float(d), "n": n_dirs, "signal": float(sig.mean()), "after": float(aft.mean()),
                     "hidden": float(np.median(hidden)),
                     "shift_px": float(np.median(np.linalg.norm(m["shift"][sl], axis=1))),
                     "pinhole_px": float(intr.fx * d / 100.0 / z)})
    half = (image_size - crop) // 2
    res = {"task": task_name, "crop": crop, "image_size": image_size, "fov_deg": fov_deg,
           "fx": float(intr.fx), "depth_m": z, "crop_range_px": half,
           "crop_range_cm": 100.0 * half * z / intr.fx,  # the sideways offset the crop's edge stands for
           "object_px": int((img[0] != np.asarray(SEGMENT_BACKGROUND, np.uint8)).any(-1).sum()),
           "rows": rows,
           "hidden_at_1cm": next((r["hidden"] for r in rows if abs(r["d_cm"] - 1.0) < 1e-9), None)}
    if grid is not None:
        _write_grid(grid, img, m, crop, n_dirs, len(offsets_cm))
    return res


def _write_grid(path, img, m, crop, n_dirs, n_off) -> None:
    """Top: the evaluated centre crops at each offset (first direction), left to right; bottom: the
    nearest training crop of the bottleneck's own view; 4x nearest-neighbour upscaling."""
    import cv2

    h = img.shape[1]
    c0 = (h - crop) // 2
    top, bottom = [], []
    for k in range(n_off):
        i = k * n_dirs
        top.append(img[1 + i, c0:c0 + crop, c0:c0 + crop])
        dy, dx = m["shift"][i]
        bottom.append(img[0, c0 + dy:c0 + dy + crop, c0 + dx:c0 + dx + crop])
    def strip(tiles):  # a 2 px grey rule between the tiles
        pad = [np.pad(t, ((2, 2), (2, 2), (0, 0)), constant_values=96) for t in tiles]
        return np.concatenate(pad, 1)

    sheet = np.concatenate([strip(top), strip(bottom)], 0).astype(np.uint8)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), cv2.resize(sheet[..., ::-1], None, fx=4, fy=4, interpolation=cv2.INTER_NEAREST)):
        raise OpgenError(f"crop_ambiguity: could not write {path}")


def _table(results: list[dict]) -> str:
    rows = [(res["task"], f"{res['depth_m'] * 100:.1f}", f"{res['crop_range_cm']:.2f}", f"{row['d_cm']:.2f}",
             f"{row['pinhole_px']:.1f}", f"{row['shift_px']:.1f}", f"{row['signal']:.2f}", f"{row['after']:.2f}",
             f"{row['hidden']:.2f}")
            for res in results for row in res["rows"]]
    head = ("task", "object depth (cm)", "crop edge (cm)", "sideways miss (cm)", "pinhole shift (px)",
            "best crop shift (px)", "signal (/255)", "after crop (/255)", "hidden")
    return markdown_table(head, rows)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--task", default="mug", help="a task name, or 'all'")
    p.add_argument("--crop", type=int, default=58, help="policy.crop_size (64 = no crop)")
    p.add_argument("--image-size", type=int, default=64)
    p.add_argument("--fov", type=float, default=70.0)
    p.add_argument("--json", default=None)
    p.add_argument("--grid", default=None, help="PNG (with --task all: one per task, the name suffixed)")
    a = p.parse_args(argv)
    try:
        from opgen_jax.world.tasks.registry import TASK_NAMES

        names = list(TASK_NAMES) if a.task == "all" else [a.task]
        out = []
        for n in names:
            g = a.grid if (a.grid is None or len(names) == 1) else str(Path(a.grid).with_stem(f"{Path(a.grid).stem}_{n}"))
            out.append(crop_ambiguity(n, crop=a.crop, image_size=a.image_size, fov_deg=a.fov, grid=g))
    except OpgenError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(_table(out))
    if a.json:
        Path(a.json).write_text(json.dumps(out if len(out) > 1 else out[0], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
