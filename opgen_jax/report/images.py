"""Image grids and labelled contact sheets (OpenCV), written atomically as PNG."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from opgen_jax.io import atomic_path

__all__ = ["contact_sheet", "save_png", "image_grid"]


def save_png(image: np.ndarray, path: str | os.PathLike) -> Path:
    """Writes an RGB uint8 image as PNG, atomically."""
    path = Path(path)
    ok, buf = cv2.imencode(".png", cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2BGR))
    if not ok:
        raise RuntimeError(f"could not encode {path}")
    with atomic_path(path) as tmp:
        tmp.write_bytes(buf.tobytes())
    return path


def _label(tile: np.ndarray, text: str, colour=(255, 255, 255)) -> np.ndarray:
    """Draws `text` on a dark strip at the bottom of `tile` (lines split on '\\n')."""
    lines = text.split("\n")
    h = 11 * len(lines) + 3
    out = tile.copy()
    out[-h:] = (0.35 * out[-h:]).astype(np.uint8)
    for i, line in enumerate(lines):
        y = tile.shape[0] - h + 11 * (i + 1)
        cv2.putText(out, line, (3, y), cv2.FONT_HERSHEY_SIMPLEX, 0.33, colour, 1, cv2.LINE_AA)
    return out


def image_grid(images: np.ndarray, cols: int, pad: int = 2, bg: int = 255) -> np.ndarray:
    """Tiles `(N, H, W, 3)` uint8 images into rows of `cols` with `pad` pixels between."""
    n, h, w = images.shape[:3]
    rows = max(1, -(-n // cols))
    sheet = np.full((rows * (h + pad) + pad, cols * (w + pad) + pad, 3), bg, np.uint8)
    for i in range(n):
        r, c = divmod(i, cols)
        sheet[pad + r * (h + pad): pad + r * (h + pad) + h, pad + c * (w + pad): pad + c * (w + pad) + w] = images[i]
    return sheet


def contact_sheet(
    images: np.ndarray,
    labels: Sequence[str] | None = None,
    *,
    cols: int = 8,
    scale: int = 2,
    title: str | None = None,
    colours: Sequence[tuple[int, int, int]] | None = None,
) -> np.ndarray:
    """A grid of frames, each upscaled by `scale` (nearest) and labelled underneath.

    Args:
      images: `(N, H, W, 3)` uint8.
      labels: one text per frame (may hold '\\n').
      cols: tiles per row.
      scale: integer upscaling so 64x64 frames stay legible.
      title: optional heading above the grid.
      colours: optional label colour per frame (e.g. by phase).

    Returns:
      The sheet as an RGB uint8 array.
    """
    images = np.asarray(images, np.uint8)
    tiles = np.repeat(np.repeat(images, scale, axis=1), scale, axis=2)
    if labels is not None:
        tiles = np.stack([
            _label(t, labels[i], (colours[i] if colours is not None else (255, 255, 255)))
            for i, t in enumerate(tiles)
        ])
    sheet = image_grid(tiles, cols)
    if title:
        head = np.full((22, sheet.shape[1], 3), 255, np.uint8)
        cv2.putText(head, title, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (20, 20, 20), 1, cv2.LINE_AA)
        sheet = np.concatenate([head, sheet], axis=0)
    return sheet
