"""`eschernet`: EscherNet (Kong et al., CVPR 2024) run from its own checkout, in its own conventions.

The facts below are read from EscherNet's repository (github.com/kxhit/EscherNet, commit 569240f):
`eval_eschernet.py` (the inference entry point), `6DoF/dataset.py` (the training loader) and
`scripts/blender_script_mvs.py` (the renderer of its GSO evaluation data).

- Poses: its `--data_type GSO*` branch reads `<obj>/render_mvs_25/model/%03d.npy`, a 3x4
  world-to-camera matrix in Blender's camera axes (x right, y up, looking down -z;
  `get_3x4_RT_matrix_from_blender`), for the first `--T_in` input views, and the target poses from
  `<obj>/render_sync_36_single/model/%03d.npy` (GSO3D, 36 targets) or
  `<obj>/render_spiral_100/model/%03d.npy` (GSO100, 100 targets), which are world-to-camera in
  OpenCV axes ("pose out 36 is in opencv coordinate": it does `pose[1:3, :] *= -1` on them).
  6DoF CaPE uses these 4x4 matrices as they are (`pose_in`, `pose_out` and their inverse
  transposes), so only relative poses matter to it, but their scale must be the training one.
- Scale: cameras at 1.5-2.2 from the object ("Objaverse training radius [1.5, 2.2]"; the 4DoF
  loader clips the radius to it), the object normalised into a unit box at the origin
  (`normalize_scene`) and every camera looking at the origin (TRACK_TO, up = +z).
- Intrinsics: fixed; `6DoF/dataset.py` sets fx = fy = 560 / (512 / 256) = 280 at 256 px, principal
  point at the centre (Blender: 35 mm lens on a 32 mm sensor, about 49.1 degrees); nothing is an
  input.
- Images: RGBA PNGs, `plt.imread`, fully transparent pixels set to white (`bg_color`), resized to
  `--resolution` (default 256); the outputs are RGB on white, written under
  `logs_6DoF/<data_type>/N<T_in>M<T_out>/<obj>/` relative to the working directory: `0.png`,
  the T_out views side by side, when T_out < 100, else `0.png` ... `99.png`. The target images
  are read too (for its `gt.png`), so they must exist. `./6DoF/` must be in the working directory
  (it does `sys.path.insert(0, "./6DoF/")`).

So the adapter: finds the object centre from what it is given (the point the query cameras look
at); re-aims each demo frame at it and resamples it to EscherNet's intrinsics (a homography: the
camera only rotates, see `object_frame`), dropping frames where the object overflows that field of
view; moves queries out until the object fits it; scales every camera distance into the training
radii; writes the folders above (one object per chunk of targets, the last one padded) and runs
`eval_eschernet.py` in a subprocess from a scratch working directory; and returns the views at the
metric, OpenCV poses of the placed queries with EscherNet's intrinsics (resized to `output_size`).
"""

from __future__ import annotations

import logging
import math
import os
import shutil
import sys
import tempfile
from pathlib import Path

import cv2
import jax
import numpy as np

from opgen_jax.errors import ConfigError, GeneratorError
from opgen_jax.generation.config import EscherNetConfig
from opgen_jax.generation.object_frame import (
    aimed_c2w,
    angular_radius,
    bounding_radius,
    half_fov,
    object_center,
    pose7,
    reaim,
    run_model,
)
from opgen_jax.generation.protocol import Generator, cam_to_world
from opgen_jax.generation.registry import register_generator
from opgen_jax.geometry import Cameras, Intrinsics, Views

__all__ = ["DATA_TYPES", "FAULTS", "BLENDER_FROM_OPENCV", "eschernet_intrinsics", "plan", "choose_data_type",
           "write_data", "read_views", "run_eschernet", "make_eschernet"]

log = logging.getLogger(__name__)

# data type -> (targets per object, folder of the target poses); both branches read OpenCV poses
DATA_TYPES = {"GSO3D": (36, "render_sync_36_single"), "GSO100": (100, "render_spiral_100")}
INPUT_FOLDER = "render_mvs_25"
# camera axes: Blender (x right, y up, z back) from OpenCV (x right, y down, z forward)
BLENDER_FROM_OPENCV = np.diag([1.0, -1.0, -1.0, 1.0])
# deliberate convention errors, for the tests that show each one is caught (see tests/generation)
FAULTS = ("inverse", "axis_flip", "scale", "centre", "fov", "resize")


def eschernet_intrinsics(cfg: EscherNetConfig, size: int | None = None) -> Intrinsics:
    """EscherNet's fixed pinhole camera at `size` pixels (default its `resolution`)."""
    size = int(size or cfg.resolution)
    f = cfg.focal_px * size / 256.0
    return Intrinsics(fx=f, fy=f, cx=size / 2.0, cy=size / 2.0, width=size, height=size)


def plan(cfg: EscherNetConfig, inputs: Views, queries: Cameras, fault: str | None = None) -> dict:
    """Where EscherNet's cameras go (metric world, OpenCV axes) and the similarity to its frame.

    Returns:
      dict: `center` (3,), `scale` (EscherNet units per metre), `keep` (indices of the inputs given
      to it), `inputs_c2w` (K, 4, 4) the kept inputs re-aimed at the centre, `queries_c2w` (Q, 4, 4)
      the placed queries, `object_radius` (m).
    """
    q_c2w = cam_to_world(np.asarray(queries.poses))
    center = object_center(inputs, q_c2w)
    if fault == "centre":  # poses left in the world frame instead of object-centred ones
        center = np.zeros(3)
    K = eschernet_intrinsics(cfg)
    limit = cfg.fov_margin * half_fov(K)
    theta = angular_radius(inputs, center)
    keep = np.nonzero((theta > 0) & (theta <= limit))[0]
    if not len(keep):
        keep = np.array([int(np.argmin(np.where(theta > 0, theta, np.inf)))])
        log.warning("eschernet: the object overflows EscherNet's field of view in every input frame; "
                    "giving it the frame where it is smallest (%.1f deg > %.1f deg)",
                    np.rad2deg(theta[keep[0]]), np.rad2deg(limit))
    rho = bounding_radius(inputs, center)
    p_in = np.asarray(inputs.cameras.poses, np.float64)[keep, 4:7]
    p_q = q_c2w[:, :3, 3]
    d_q = np.linalg.norm(p_q - center, axis=1)
    r_q = np.maximum(d_q, rho / math.sin(limit))
    dirs = (p_q - center) / np.maximum(d_q, 1e-12)[:, None]
    p_q = center + dirs * r_q[:, None]
    d_all = np.concatenate([np.linalg.norm(p_in - center, axis=1), r_q])
    lo, hi = cfg.radius_range
    # log-centred: the nearest and farthest cameras sit symmetrically (in log) about the training
    # radii's geometric mean, inside them whenever the distances' ratio fits
    scale = math.sqrt(lo * hi / (float(d_all.min()) * float(d_all.max())))
    return {"center": center, "scale": scale, "keep": keep, "inputs_c2w": aimed_c2w(p_in, center),
            "queries_c2w": aimed_c2w(p_q, center), "object_radius": rho}


def _w2c(c2w: np.ndarray, center: np.ndarray, scale: float) -> np.ndarray:
    """World-to-camera (OpenCV axes) in EscherNet's frame: object-centred, `scale` units per metre."""
    T = np.asarray(c2w, np.float64).copy()
    T[:, :3, 3] = (T[:, :3, 3] - center) * scale
    return np.linalg.inv(T)


def _write_rgba(path: Path, rgb: np.ndarray, mask: np.ndarray) -> None:
    rgba = np.concatenate([rgb, (np.asarray(mask, np.uint8) * 255)[..., None]], axis=-1)
    if not cv2.imwrite(str(path), cv2.cvtColor(rgba, cv2.COLOR_RGBA2BGRA)):
        raise GeneratorError(f"could not write {path}")


def choose_data_type(cfg: EscherNetConfig, n_queries: int) -> str:
    """`cfg.data_type`, or for "auto" the one that generates the fewest views for `n_queries`."""
    if cfg.data_type != "auto":
        return cfg.data_type
    return min(DATA_TYPES, key=lambda k: (math.ceil(n_queries / DATA_TYPES[k][0]) * DATA_TYPES[k][0], -DATA_TYPES[k][0]))


def write_data(data_dir: Path, cfg: EscherNetConfig, inputs: Views, p: dict, data_type: str,
               fault: str | None = None) -> list[str]:
    """Writes EscherNet's GSO layout (module docstring) for the plan `p`; returns the object names."""
    center, scale = p["center"], p["scale"]
    K = eschernet_intrinsics(cfg)
    src_c2w = cam_to_world(np.asarray(inputs.cameras.poses))
    in_w2c = BLENDER_FROM_OPENCV @ _w2c(p["inputs_c2w"], center, scale)
    q_c2w = p["queries_c2w"]
    if fault == "scale":  # each target at the first training radius (its Franka recipe), not the inputs' scale
        d = np.linalg.norm(q_c2w[:, :3, 3] - center, axis=1)
        q_w2c = _w2c(q_c2w, center, 1.0)
        q_w2c[:, :3, 3] *= (cfg.radius_range[0] / d)[:, None]
    else:
        q_w2c = _w2c(q_c2w, center, scale)
    if fault == "axis_flip":  # targets written in Blender axes, which EscherNet flips again
        q_w2c = BLENDER_FROM_OPENCV @ q_w2c
    if fault == "inverse":  # camera-to-world where it reads world-to-camera
        in_w2c, q_w2c = np.linalg.inv(in_w2c), np.linalg.inv(q_w2c)
    images = []
    for j, i in enumerate(p["keep"]):
        img, m = np.asarray(inputs.images[i]), np.asarray(inputs.masks[i], bool)
        if fault == "resize":  # the demo frame resized as if it had EscherNet's camera
            rgb = np.where(m[..., None], img, np.uint8(255))
            rgb = cv2.resize(rgb, (K.width, K.height), interpolation=cv2.INTER_LINEAR)
            m = cv2.resize(m.astype(np.float32), (K.width, K.height), interpolation=cv2.INTER_LINEAR) >= 0.5
            images.append((np.where(m[..., None], rgb, np.uint8(255)), m))
        else:
            images.append(reaim(img, m, inputs.cameras.intrinsics, src_c2w[i, :3, :3], K, p["inputs_c2w"][j, :3, :3]))
    n_t, folder = DATA_TYPES[data_type]
    Q = len(q_w2c)
    names = []
    blank_target = np.zeros((8, 8, 4), np.uint8)  # its loader reads a target image (gt.png) it never compares with
    for k in range(math.ceil(Q / n_t)):
        name = f"opgen_{k:03d}"
        names.append(name)
        d_in = data_dir / name / INPUT_FOLDER / "model"
        d_out = data_dir / name / folder / "model"
        d_in.mkdir(parents=True)
        d_out.mkdir(parents=True)
        for j, (rgb, m) in enumerate(images):
            _write_rgba(d_in / f"{j:03d}.png", rgb, m)
            np.save(d_in / f"{j:03d}.npy", in_w2c[j, :3, :])
        chunk = list(range(k * n_t, min(Q, (k + 1) * n_t)))
        chunk += [chunk[-1]] * (n_t - len(chunk))  # padding: repeats of the last target
        for t, qi in enumerate(chunk):
            np.save(d_out / f"{t:03d}.npy", q_w2c[qi, :3, :])
            cv2.imwrite(str(d_out / f"{t:03d}.png"), blank_target)
    return names


def read_views(out_root: Path, names: list[str], n_queries: int, data_type: str, cfg: EscherNetConfig) -> tuple:
    """Reads EscherNet's outputs: `(Q, R, R, 3)` uint8 RGB and masks (non-white pixels)."""
    n_t, _ = DATA_TYPES[data_type]
    R = cfg.resolution
    imgs = []
    for name in names:
        d = out_root / name
        files = [d / "0.png"] if n_t < 100 else [d / f"{i}.png" for i in range(n_t)]
        tiles = []
        for f in files:
            im = cv2.imread(str(f), cv2.IMREAD_COLOR)
            if im is None:
                raise GeneratorError(f"EscherNet wrote no readable {f}")
            im = cv2.cvtColor(im, cv2.COLOR_BGR2RGB)
            tiles.extend(np.split(im, im.shape[1] // R, axis=1) if n_t < 100 else [im])
        if len(tiles) != n_t or any(t.shape[:2] != (R, R) for t in tiles):
            raise GeneratorError(f"EscherNet output in {d} is not {n_t} views of {R}x{R} pixels")
        imgs.extend(tiles)
    images = np.stack(imgs[:n_queries])
    masks = ~np.all(images >= cfg.background_threshold, axis=-1)
    return images, masks


def _env(cfg: EscherNetConfig) -> dict:
    env = dict(os.environ)
    dev = cfg.device.strip()
    if dev == "cpu":
        env["CUDA_VISIBLE_DEVICES"] = ""
    elif dev:
        env["CUDA_VISIBLE_DEVICES"] = dev.split(":", 1)[1] if dev.startswith("cuda:") else dev
    return env


def run_eschernet(cfg: EscherNetConfig, inputs: Views, queries: Cameras, key: jax.Array | None = None, *,
                  fault: str | None = None) -> Views:
    """EscherNet's views of the object from (about) the query directions.

    Args:
      cfg: the adapter's options.
      inputs: the demo's selected frames, masks, OpenCV camera-to-world poses (m), intrinsics.
      queries: where views are wanted; each becomes a camera on the same ray from the object
        centre, looking at it, far enough for EscherNet's field of view.
      key: seed of its sampler.
      fault: one of `FAULTS`, only for tests: injects that convention error.

    Returns:
      `Q` views in query order at the placed cameras (metric, OpenCV), EscherNet's intrinsics at
      `output_size`.

    Raises:
      ConfigError: no or no valid EscherNet checkout configured.
      GeneratorError: it fails, times out, or writes the wrong outputs.
    """
    cfg.validate()
    if fault is not None and fault not in FAULTS:
        raise ValueError(f"unknown fault {fault!r}; valid: {FAULTS}")
    if not cfg.repo:
        raise ConfigError("generator 'eschernet' needs generator.eschernet.repo=<your EscherNet checkout "
                          "(git clone https://github.com/kxhit/EscherNet)>; see docs/eschernet.md")
    repo = Path(cfg.repo).expanduser().resolve()
    script = repo / "eval_eschernet.py"
    if not script.is_file() or not (repo / "6DoF").is_dir():
        raise ConfigError(f"generator.eschernet.repo={cfg.repo!r} is not an EscherNet checkout "
                          "(needs eval_eschernet.py and 6DoF/)")
    p = plan(cfg, inputs, queries, fault)
    data_type = choose_data_type(cfg, len(queries))
    n_t = DATA_TYPES[data_type][0]
    n_in = len(p["keep"])
    seed = 0 if key is None else int(jax.random.randint(key, (), 0, 2**31 - 1))
    tmp = Path(tempfile.mkdtemp(prefix="opgen-eschernet-"))
    try:
        names = write_data(tmp / "data", cfg, inputs, p, data_type, fault)
        work = tmp / "work"
        work.mkdir()
        os.symlink(repo / "6DoF", work / "6DoF", target_is_directory=True)
        cmd = [cfg.python or sys.executable, str(script), "--pretrained_model_name_or_path", cfg.checkpoint,
               "--data_dir", str(tmp / "data"), "--data_type", data_type, "--cape_type", "6DoF",
               "--T_in", str(n_in), "--seed", str(seed), "--resolution", str(cfg.resolution),
               "--guidance_scale", str(cfg.guidance_scale), *map(str, cfg.extra_args)]
        log.info("eschernet: %d inputs, %d queries (%s, %d objects), scale %.3f units/m, centre %s",
                 n_in, len(queries), data_type, len(names), p["scale"], np.round(p["center"], 4).tolist())
        proc = run_model(cmd, name="EscherNet", key="eschernet", timeout_s=cfg.timeout_s, cwd=work, env=_env(cfg))
        log.debug("eschernet stderr:\n%s", (proc.stderr or "")[-4000:])
        out_root = work / "logs_6DoF" / data_type / f"N{n_in}M{n_t}"
        images, masks = read_views(out_root, names, len(queries), data_type, cfg)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    size = cfg.output_size or cfg.resolution
    if size != cfg.resolution:
        images = np.stack([cv2.resize(im, (size, size), interpolation=cv2.INTER_AREA) for im in images])
        masks = np.stack([cv2.resize(m.astype(np.float32), (size, size), interpolation=cv2.INTER_AREA) >= 0.5
                          for m in masks])
    intr = eschernet_intrinsics(cfg, size)
    if fault == "fov":  # the views labelled with the queries' field of view instead of EscherNet's
        qi = queries.intrinsics
        intr = Intrinsics.from_fov(float(np.rad2deg(2 * np.arctan(0.5 * qi.width / qi.fx))), size, size)
    cams = Cameras(poses=pose7(p["queries_c2w"]).astype(np.float32), intrinsics=intr)
    return Views(images=images, masks=masks, cameras=cams, depth=None)


@register_generator("eschernet")
def make_eschernet(cfg, *, task=None, device: str | None = None) -> Generator:
    del task, device  # it sees only the demo's frames; its device is generator.eschernet.device
    cfg.eschernet.validate()
    # its views are at cameras it places (on the query rays, its own intrinsics), not at the queries
    return Generator("eschernet", lambda inputs, queries, key: run_eschernet(cfg.eschernet, inputs, queries, key),
                     any_pose=False)
