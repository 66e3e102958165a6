"""Choosing the generator's input frames from a demonstration (paper §III-C: 5 frames)."""

from __future__ import annotations

import numpy as np

from opgen_jax.demo import Demo
from opgen_jax.errors import DemoError
from opgen_jax.geometry import Cameras, Views

__all__ = ["select_input_frames", "input_views"]


def select_input_frames(demo: Demo, n: int = 5, *, min_mask_fraction: float = 0.005) -> np.ndarray:
    """Indices of `n` frames spread evenly over the demo's motion phase.

    The motion phase is frames `0 .. bottleneck_index` (the approach; the skill phase sees the
    object from too close and with the gripper in the way). Frames whose object mask covers less
    than `min_mask_fraction` of the image are skipped (the object out of view tells a generator
    nothing); of the rest, `n` are taken at evenly spaced ranks, first and last included.

    Args:
      demo: the demonstration.
      n: number of frames.
      min_mask_fraction: minimum fraction of object pixels for a frame to be eligible.

    Returns:
      `(m,)` int64 increasing frame indices, `m = min(n, eligible frames)`.

    Raises:
      DemoError: no motion-phase frame shows the object.
    """
    last = int(demo.bottleneck_index) if demo.bottleneck_index > 0 else demo.num_frames - 1
    masks = np.asarray(demo.masks[: last + 1])
    frac = masks.reshape(masks.shape[0], -1).mean(axis=1)
    eligible = np.nonzero(frac >= min_mask_fraction)[0]
    if eligible.size == 0:
        raise DemoError(
            f"demo.masks: none of the {last + 1} motion-phase frames shows the object "
            f"(mask fraction >= {min_mask_fraction}); check the masks or the segmentation"
        )
    if eligible.size <= n:
        return eligible.astype(np.int64)
    ranks = np.round(np.linspace(0, eligible.size - 1, n)).astype(np.int64)
    return eligible[ranks].astype(np.int64)


def input_views(demo: Demo, indices: np.ndarray) -> Views:
    """The demo frames at `indices` as posed `Views` (images, masks, depth when recorded)."""
    idx = np.asarray(indices, np.int64)
    depth = None if demo.depth is None else np.asarray(demo.depth)[idx]
    cams = Cameras(poses=np.asarray(demo.cam_poses, np.float32)[idx], intrinsics=demo.intrinsics)
    return Views(images=np.asarray(demo.images)[idx], masks=np.asarray(demo.masks)[idx], cameras=cams, depth=depth)
