"""Report figures: the rendering comparison grid (paper Fig. 5)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import cv2
import numpy as np

from opgen_jax.report.images import _label, image_grid, save_png

__all__ = ["rendering_grid"]


def rendering_grid(
    rows: Mapping[str, np.ndarray],
    *,
    column_labels: Sequence[str] | None = None,
    scale: int = 2,
    title: str | None = None,
    path: str | os.PathLike | None = None,
) -> np.ndarray:
    """A grid of methods (rows) by viewpoints (columns), like the paper's Fig. 5.

    Args:
      rows: ordered `name -> (V, H, W, 3) uint8` images, e.g. GT | scan (UB) | hull | partial |
        pcd over the same `V` (5) viewpoints; every entry must have the same shape.
      column_labels: `V` texts drawn on the tiles of the first row (e.g. "az 180").
      scale: integer nearest-neighbour upscaling of each tile.
      title: optional heading.
      path: where to save the PNG (atomically), or None.

    Returns:
      The grid as an RGB uint8 image, one labelled column of row names on the left.
    """
    if not rows:
        raise ValueError("rendering_grid needs at least one row")
    names = list(rows)
    stacks = [np.asarray(rows[n], np.uint8) for n in names]
    shape = stacks[0].shape
    for n, s in zip(names, stacks, strict=True):
        if s.shape != shape or s.ndim != 4 or s.shape[-1] != 3:
            raise ValueError(f"rendering_grid row {n!r} has shape {s.shape}; every row must be {shape} (V, H, W, 3)")
    V, H, W = shape[:3]
    tiles = np.repeat(np.repeat(np.concatenate(stacks), scale, axis=1), scale, axis=2)
    if column_labels is not None:
        if len(column_labels) != V:
            raise ValueError(f"column_labels has {len(column_labels)} entries for {V} viewpoints")
        tiles[:V] = np.stack([_label(t, column_labels[i]) for i, t in enumerate(tiles[:V])])
    pad = 2
    grid = image_grid(tiles, cols=V, pad=pad)
    label_w = 90
    side = np.full((grid.shape[0], label_w, 3), 255, np.uint8)
    for r, name in enumerate(names):
        y = pad + r * (H * scale + pad) + (H * scale) // 2 + 4
        cv2.putText(side, name, (4, y), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (20, 20, 20), 1, cv2.LINE_AA)
    sheet = np.concatenate([side, grid], axis=1)
    if title:
        head = np.full((22, sheet.shape[1], 3), 255, np.uint8)
        cv2.putText(head, title, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (20, 20, 20), 1, cv2.LINE_AA)
        sheet = np.concatenate([head, sheet], axis=0)
    if path is not None:
        save_png(sheet, Path(path))
    return sheet
