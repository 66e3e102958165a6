"""Typed config of the augmentation stage (rendering, labelling, oversampling)."""

from __future__ import annotations

import dataclasses

__all__ = ["AugmentConfig"]


@dataclasses.dataclass
class AugmentConfig:
    """Turning anchored trajectories into a labelled dataset (paper §III-D, "Rendering and Action
    Assignment"). Smoke-sized: `num_points=300, render_batch=256`.

    Attributes:
      num_points: K, data points in the dataset (the paper: 20000). The ATG stage is asked for
        exactly this many poses.
      horizon: actions per sample (the policy's prediction horizon, 4).
      gripper_radius: a pose within this distance (m) of the bottleneck is labelled "close" (1 cm).
      oversample_fraction: share of the sampling mass given to near-bottleneck samples (the
        paper: under 1 % of the poses are near the bottleneck, so it oversamples them); 0 keeps
        uniform weights.
      render_batch: cameras per render call.
      renderer: what renders the new views: "field" (each method's own: the fitted radiance
        field, the paper's choice, or the point splatter for op_pcd), "mesh" (where a method
        renders the field, render the field's extracted radiance-coloured mesh with the warp ray
        caster: ~300x faster on a CPU, used by the cpu and smoke presets), "gt" (the ground-truth
        renderer: a perfect generator), "generator" (the generator itself).
    """

    num_points: int = 20000
    horizon: int = 4
    gripper_radius: float = 0.01
    oversample_fraction: float = 0.1
    render_batch: int = 4096
    renderer: str = "field"
