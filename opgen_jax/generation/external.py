"""`external`: any outside novel-view model through a folder + command protocol.

Input folder (`{in_dir}`), written here:
  images/000.png ...   the N input views, RGB (`masks/000.png`: the object masks, 0/255)
  poses.npy            (N, 4, 4) float64 camera-to-world matrices, OpenCV axes (x right, y down,
                       z forward), world metres, z up
  query_poses.npy      (Q, 4, 4) float64 the same for the views to generate
  intrinsics.json      {"inputs": {fx, fy, cx, cy, width, height}, "queries": {...}} in pixels
Output folder (`{out_dir}`), read back:
  images/000.png ...   exactly Q images of the queries' size, in query order; RGBA means the alpha
                       channel is the object mask (alpha >= 128)
  masks/000.png        optional masks (nonzero = object) when the images are RGB; without either,
                       pixels with every channel >= `background_threshold` are background (white)

This protocol passes the demo's own conventions through unchanged (camera-to-world, metres, the
demo's intrinsics). A model with conventions of its own needs them converted, exactly: for
EscherNet use `generator=eschernet` (opgen_jax/generation/eschernet.py: world-to-camera poses,
object-centred at its training radius, its fixed intrinsics), for Zero123++ `generator=zero123pp`.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
from pathlib import Path

import cv2
import jax
import numpy as np

from opgen_jax.errors import ConfigError, GeneratorError
from opgen_jax.generation.config import ExternalConfig
from opgen_jax.generation.protocol import Generator
from opgen_jax.generation.registry import register_generator
from opgen_jax.geometry import Cameras, Views
from opgen_jax.geometry.host import pose_to_matrix

__all__ = ["write_inputs", "read_outputs", "run_external", "make_external"]


def _write_png(path: Path, img: np.ndarray) -> None:
    img = np.asarray(img, np.uint8)
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    if not cv2.imwrite(str(path), img):
        raise GeneratorError(f"could not write {path}")


def write_inputs(in_dir: str | Path, inputs: Views, queries: Cameras) -> None:
    """Writes the input folder layout described in the module docstring."""
    d = Path(in_dir)
    (d / "images").mkdir(parents=True, exist_ok=True)
    (d / "masks").mkdir(exist_ok=True)
    for i in range(len(inputs)):
        _write_png(d / "images" / f"{i:03d}.png", np.asarray(inputs.images[i]))
        _write_png(d / "masks" / f"{i:03d}.png", np.asarray(inputs.masks[i], np.uint8) * 255)
    np.save(d / "poses.npy", pose_to_matrix(np.asarray(inputs.cameras.poses)))
    np.save(d / "query_poses.npy", pose_to_matrix(np.asarray(queries.poses)))
    (d / "intrinsics.json").write_text(json.dumps(
        {"inputs": inputs.cameras.intrinsics.to_dict(), "queries": queries.intrinsics.to_dict()}, indent=2))


def read_outputs(out_dir: str | Path, queries: Cameras, background_threshold: int = 250) -> Views:
    """Reads `out_dir/images/*.png` (and masks) as `Views` at the queries.

    Raises:
      GeneratorError: missing folder, wrong number of images, wrong size, unreadable file.
    """
    d = Path(out_dir) / "images"
    files = sorted(d.glob("*.png")) if d.is_dir() else []
    Q = len(queries)
    W, H = queries.intrinsics.width, queries.intrinsics.height
    if len(files) != Q:
        raise GeneratorError(f"external generator wrote {len(files)} images to {d}, expected {Q} (one per query pose)")
    images, masks = [], []
    for f in files:
        img = cv2.imread(str(f), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise GeneratorError(f"external generator output {f} is not a readable PNG")
        if img.shape[:2] != (H, W):
            raise GeneratorError(
                f"external generator output {f} is {img.shape[1]}x{img.shape[0]} pixels, expected {W}x{H} (the queries' size)")
        if img.ndim == 2:
            img = np.repeat(img[..., None], 3, axis=-1)
        if img.dtype != np.uint8:
            img = (img.astype(np.float64) / np.iinfo(img.dtype).max * 255).round().astype(np.uint8)
        rgb = cv2.cvtColor(np.ascontiguousarray(img[..., :3]), cv2.COLOR_BGR2RGB)
        mask_file = Path(out_dir) / "masks" / f.name
        if img.shape[-1] == 4:
            m = img[..., 3] >= 128
        elif mask_file.exists():
            m_img = cv2.imread(str(mask_file), cv2.IMREAD_GRAYSCALE)
            if m_img is None or m_img.shape != (H, W):
                raise GeneratorError(f"external generator mask {mask_file} is unreadable or not {W}x{H}")
            m = m_img > 0
        else:
            m = ~np.all(rgb >= background_threshold, axis=-1)
        images.append(rgb)
        masks.append(m)
    return Views(images=np.stack(images), masks=np.stack(masks), cameras=queries, depth=None)


def run_external(cfg: ExternalConfig, inputs: Views, queries: Cameras, key: jax.Array | None = None) -> Views:
    """Writes the inputs, runs `cfg.command` (with `{in_dir}`, `{out_dir}`, `{seed}` filled in),
    reads the outputs.

    Raises:
      ConfigError: no command configured.
      GeneratorError: the program is missing, exits non-zero (the message has its stderr tail),
        times out, or writes the wrong number or size of images.
    """
    if not cfg.command:
        raise ConfigError("generator 'external' needs generation.external.command, e.g. "
                          "['python', 'my_generator.py', '{in_dir}', '{out_dir}']")
    seed = 0 if key is None else int(jax.random.randint(key, (), 0, 2**31 - 1))
    tmp = Path(tempfile.mkdtemp(prefix="opgen-external-"))
    try:
        in_dir, out_dir = tmp / "in", tmp / "out"
        out_dir.mkdir(parents=True)
        write_inputs(in_dir, inputs, queries)
        args = [str(a).format(in_dir=in_dir, out_dir=out_dir, seed=seed) for a in cfg.command]
        if shutil.which(args[0]) is None and not Path(args[0]).is_file():
            raise GeneratorError(f"external generator command not found: {args[0]!r} (generation.external.command)")
        try:
            proc = subprocess.run(args, capture_output=True, text=True, timeout=cfg.timeout_s)
        except FileNotFoundError as e:
            raise GeneratorError(f"external generator command not found: {args[0]!r}: {e}") from e
        except PermissionError as e:
            raise GeneratorError(f"external generator command is not executable: {args[0]!r}: {e}") from e
        except subprocess.TimeoutExpired as e:
            raise GeneratorError(f"external generator {args[0]!r} timed out after {cfg.timeout_s} s") from e
        if proc.returncode != 0:
            tail = (proc.stderr or "").strip()[-2000:]
            raise GeneratorError(f"external generator {' '.join(args)!r} exited with status {proc.returncode}:\n{tail}")
        return read_outputs(out_dir, queries, cfg.background_threshold)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


@register_generator("external")
def make_external(cfg, *, task=None, device: str | None = None) -> Generator:
    del task, device
    return Generator("external", lambda inputs, queries, key: run_external(cfg.external, inputs, queries, key))
