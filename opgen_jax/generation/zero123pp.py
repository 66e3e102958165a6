"""`zero123pp`: Zero123++ v1.2 (Shi et al. 2023), one image in, its fixed six views out.

Its conventions, from its repository (github.com/SUDO-AI-3D/zero123plus, commit 7d0315c: README
"Camera Parameters", `diffusers-support/pipeline.py`, `gradio_app.py`): one square condition image
(RGBA is pasted on grey 127, `to_rgb_image`; the demo centres the object at 0.75 of the square,
`preprocess(..., rescale=True)`); no pose input; the output is one 640 x 960 image (the pipeline's
`width=640, height=960`) of 3 x 2 tiles of 320 px, read row by row (`gen_multiview` crops
`for y ... for x ...`), on grey ("the `zero` for Stable Diffusion VAE"); the tiles' cameras are
fixed: azimuths 30, 90, 150, 210, 270, 330 degrees relative to the input view, elevations 20, -10,
20, -10, 20, -10 degrees absolute, field of view 30 degrees (v1.2), and "a normalized object size"
whatever the input.

Unlike EscherNet it takes no poses and ignores the queries; what ties its views to the world is the
input view's azimuth about the object (known from the demo pose), world up (its elevations are
absolute) and the camera distance, which its README does not give: the adapter reads it off the
outputs, the distance at which the tile nearest in direction to a demo frame shows the object's
silhouette at the frame's radius about the centre (`_distance`). Not verified against the real model: the sense of its azimuths (taken as
counter-clockwise about world +z seen from above, the way 3D-from-Zero123++ pipelines build their
cameras). See docs/eschernet.md.
"""

from __future__ import annotations

import math
import shutil
import sys
import tempfile
from pathlib import Path

import cv2
import jax
import numpy as np

from opgen_jax.errors import GeneratorError
from opgen_jax.generation.config import Zero123ppConfig
from opgen_jax.generation.object_frame import (
    aimed_c2w,
    angular_radius,
    object_center,
    pose7,
    reaim,
    run_model,
)
from opgen_jax.generation.protocol import Generator, cam_to_world
from opgen_jax.generation.registry import register_generator
from opgen_jax.geometry import Cameras, Intrinsics, Views

__all__ = ["RUNNER", "FAULTS", "tile_intrinsics", "choose_frames", "output_c2w", "condition_image", "run_pipeline",
           "views_from_grid", "run_zero123pp", "make_zero123pp"]

RUNNER = Path(__file__).with_name("zero123pp_run.py")
GREY = 127
# deliberate convention errors, for the tests (tests/generation/test_zero123pp.py)
FAULTS = ("absolute_azimuth", "relative_elevation", "input_distance", "column_order", "white_background")


def tile_intrinsics(fov_deg: float, size: int) -> Intrinsics:
    return Intrinsics.from_fov(fov_deg, size, size)


def choose_frames(inputs: Views, center: np.ndarray, n: int) -> np.ndarray:
    """Indices of the `n` frames to condition on: the object largest, whole (not touching the border)."""
    theta = angular_radius(inputs, center)
    m = np.asarray(inputs.masks, bool)
    border = m[:, 0].any(1) | m[:, -1].any(1) | m[:, :, 0].any(1) | m[:, :, -1].any(1)
    order = np.lexsort((-theta, border | (theta == 0)))  # whole frames first, then by size
    return order[:n]


def output_c2w(cfg: Zero123ppConfig, center: np.ndarray, input_pos: np.ndarray, distance: float,
               fault: str | None = None) -> np.ndarray:
    """`(6, 4, 4)` OpenCV camera-to-world of its six tiles, row by row, for an input camera at `input_pos`."""
    v = np.asarray(input_pos, np.float64) - center
    az0 = 0.0 if fault == "absolute_azimuth" else math.atan2(v[1], v[0])
    el0 = math.asin(v[2] / np.linalg.norm(v)) if fault == "relative_elevation" else 0.0
    az = az0 + np.deg2rad(np.asarray(cfg.azimuths_deg, np.float64))
    el = el0 + np.deg2rad(np.asarray(cfg.elevations_deg, np.float64))
    d = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], 1)
    return aimed_c2w(center + distance * d, center)


def _split(grid: np.ndarray, tile: int, fault: str | None) -> list[np.ndarray]:
    if grid.shape[:2] != (3 * tile, 2 * tile):
        raise GeneratorError(f"Zero123++ output is {grid.shape[1]}x{grid.shape[0]}, expected {2 * tile}x{3 * tile}")
    rows, cols = range(3), range(2)
    cells = [(r, c) for c in cols for r in rows] if fault == "column_order" else [(r, c) for r in rows for c in cols]
    return [grid[r * tile:(r + 1) * tile, c * tile:(c + 1) * tile] for r, c in cells]


def _mask(tile_img: np.ndarray, cfg: Zero123ppConfig, fault: str | None) -> np.ndarray:
    if fault == "white_background":
        return ~np.all(tile_img >= 250, axis=-1)
    return ~np.all(np.abs(tile_img.astype(np.int16) - GREY) <= cfg.background_tolerance, axis=-1)


def _distance(inputs: Views, center: np.ndarray, tiles: Views) -> float:
    """Its camera distance (m): a demo frame and the tile seen from the nearest direction show the
    object's silhouette at about the same radius about the centre, `d_i sin(theta_i)` in the frame,
    `D sin(theta_k)` in the tile (`tiles` carry unit-distance cameras)."""
    th_in, th_t = angular_radius(inputs, center), angular_radius(tiles, center)
    if not np.any(th_t > 0):
        raise GeneratorError("Zero123++ returned views without an object (all background)")
    v_in = np.asarray(inputs.cameras.poses, np.float64)[:, 4:7] - center
    d_in = np.linalg.norm(v_in, axis=1)
    u_t = np.asarray(tiles.cameras.poses, np.float64)[:, 4:7] - center
    cos = (u_t / np.linalg.norm(u_t, axis=1, keepdims=True)) @ (v_in / d_in[:, None]).T
    cos[th_t <= 0] = -np.inf
    cos[:, th_in <= 0] = -np.inf
    k, i = np.unravel_index(int(np.argmax(cos)), cos.shape)
    return float(d_in[i] * np.sin(th_in[i]) / np.sin(th_t[k]))


def condition_image(cfg: Zero123ppConfig, inputs: Views, center: np.ndarray, i: int) -> np.ndarray:
    """`(tile, tile, 4)` RGBA: frame `i` re-aimed at the object by a virtual square camera on the
    frame's centre, zoomed so the object's bounding circle spans `input_fill` of it."""
    src = cam_to_world(np.asarray(inputs.cameras.poses)[i:i + 1])[0]
    virt = aimed_c2w(src[None, :3, 3], center)[0]
    theta = angular_radius(Views(images=inputs.images[i:i + 1], masks=inputs.masks[i:i + 1],
                                 cameras=Cameras(poses=np.asarray(inputs.cameras.poses)[i:i + 1],
                                                 intrinsics=inputs.cameras.intrinsics)), center)[0]
    half = math.atan(math.tan(max(theta, 1e-3)) / cfg.input_fill)
    f = 0.5 * cfg.tile / math.tan(half)
    K = Intrinsics(fx=f, fy=f, cx=cfg.tile / 2, cy=cfg.tile / 2, width=cfg.tile, height=cfg.tile)
    rgb, m = reaim(np.asarray(inputs.images[i]), np.asarray(inputs.masks[i], bool), inputs.cameras.intrinsics,
                   src[:3, :3], K, virt[:3, :3])
    return np.concatenate([rgb, (m.astype(np.uint8) * 255)[..., None]], -1)


def run_pipeline(cfg: Zero123ppConfig, rgba: np.ndarray, seed: int) -> np.ndarray:
    """Runs Zero123++ (`zero123pp_run.py` under `cfg.python`) on one RGBA image; its RGB grid."""
    tmp = Path(tempfile.mkdtemp(prefix="opgen-zero123pp-"))
    try:
        # run from a copy: a script's folder leads sys.path, and this package's holds a `select.py`
        runner = Path(shutil.copy(RUNNER, tmp / RUNNER.name))
        cond, out = tmp / "cond.png", tmp / "grid.png"
        cv2.imwrite(str(cond), cv2.cvtColor(rgba, cv2.COLOR_RGBA2BGRA))
        cmd = [cfg.python or sys.executable, str(runner), str(cond), str(out), "--model", cfg.model,
               "--custom-pipeline", cfg.custom_pipeline, "--steps", str(cfg.steps),
               "--guidance-scale", str(cfg.guidance_scale), "--seed", str(seed), "--device", cfg.device]
        run_model(cmd, name="Zero123++", key="zero123pp", timeout_s=cfg.timeout_s)
        grid = cv2.imread(str(out), cv2.IMREAD_COLOR)
        if grid is None:
            raise GeneratorError(f"Zero123++ wrote no readable grid {out}")
        return cv2.cvtColor(grid, cv2.COLOR_BGR2RGB)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def views_from_grid(cfg: Zero123ppConfig, inputs: Views, center: np.ndarray, i: int, grid: np.ndarray,
                    fault: str | None = None) -> Views:
    """Its six tiles as views at metric OpenCV cameras, for a run conditioned on frame `i`."""
    tiles = _split(grid, cfg.tile, fault)
    masks = [_mask(t, cfg, fault) for t in tiles]
    p_in = np.asarray(inputs.cameras.poses, np.float64)[i, 4:7]
    unit = Views(images=np.stack(tiles), masks=np.stack(masks),
                 cameras=Cameras(poses=pose7(output_c2w(cfg, center, p_in, 1.0, fault)),
                                 intrinsics=tile_intrinsics(cfg.fov_deg, cfg.tile)))
    distance = _distance(inputs, center, unit)
    if fault == "input_distance":  # the output cameras taken at the input camera's distance
        distance = float(np.linalg.norm(p_in - center))
    size = cfg.output_size or cfg.tile
    images, out_masks = [], []
    for t, m in zip(tiles, masks, strict=True):
        if size != cfg.tile:
            t = cv2.resize(t, (size, size), interpolation=cv2.INTER_AREA)
            m = cv2.resize(m.astype(np.float32), (size, size), interpolation=cv2.INTER_AREA) >= 0.5
        images.append(np.where(m[..., None], t, np.uint8(255)))
        out_masks.append(m)
    cams = Cameras(poses=pose7(output_c2w(cfg, center, p_in, distance, fault)).astype(np.float32),
                   intrinsics=tile_intrinsics(cfg.fov_deg, size))
    return Views(images=np.stack(images), masks=np.stack(out_masks), cameras=cams, depth=None)


def run_zero123pp(cfg: Zero123ppConfig, inputs: Views, queries: Cameras, key: jax.Array | None = None, *,
                  fault: str | None = None) -> Views:
    """Zero123++'s six views around each of `cfg.n_runs` demo frames, at metric OpenCV cameras.

    Args:
      cfg: the adapter's options.
      inputs: the demo's selected frames, masks, poses and intrinsics.
      queries: used only to locate the object (the point they look at); its views are its own.
      key: seed of its sampler.
      fault: one of `FAULTS`, only for tests.

    Returns:
      `6 * n_runs` views, intrinsics of its 30-degree tiles at `output_size`.

    Raises:
      GeneratorError: it fails, times out, or writes a wrong grid.
    """
    cfg.validate()
    if fault is not None and fault not in FAULTS:
        raise ValueError(f"unknown fault {fault!r}; valid: {FAULTS}")
    center = object_center(inputs, cam_to_world(np.asarray(queries.poses)))
    seed = 0 if key is None else int(jax.random.randint(key, (), 0, 2**31 - 1))
    runs = []
    for run, i in enumerate(choose_frames(inputs, center, cfg.n_runs)):
        grid = run_pipeline(cfg, condition_image(cfg, inputs, center, int(i)), seed + run)
        runs.append(views_from_grid(cfg, inputs, center, int(i), grid, fault))
    return Views(images=np.concatenate([v.images for v in runs]), masks=np.concatenate([v.masks for v in runs]),
                 cameras=Cameras(poses=np.concatenate([np.asarray(v.cameras.poses) for v in runs]),
                                 intrinsics=runs[0].cameras.intrinsics), depth=None)


@register_generator("zero123pp")
def make_zero123pp(cfg, *, task=None, device: str | None = None) -> Generator:
    del task, device  # it sees only the demo's frames; its device is generator.zero123pp.device
    cfg.zero123pp.validate()
    return Generator("zero123pp", lambda inputs, queries, key: run_zero123pp(cfg.zero123pp, inputs, queries, key),
                     any_pose=False)
