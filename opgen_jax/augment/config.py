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
      gripper_radius: a pose within this distance (m) of the bottleneck is labelled "close" (1 cm),
        and the poses within it are the ones oversampled.
      close_radius: None (the default) labels "close" within `gripper_radius`, as the paper. A
        distance (m) labels "close" only the poses within it, while the oversampling keeps
        `gripper_radius`: a policy that reproduces the labels then commands the skill inside
        `close_radius`, with a margin to the 1 cm success criterion (docs/stops.md).
      densify_radius: 0 (the default) keeps the ATG poses as they are. A distance (m): each
        trajectory's steps within it of the bottleneck are subdivided (SLERP) so that none is
        longer than `densify_step`; the dataset then holds more than `num_points` samples, the
        added ones rendered like the others (docs/stops.md). Not applied to `no_aug` (the demo's
        own frames: there is nothing to render the added poses with).
      densify_step: the longest step (m) left within `densify_radius` (1 mm).
        Both near-bottleneck options are off by default; the paper's text that leaves room for them
        is quoted in `opgen_jax/augment/near.py`.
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
    close_radius: float | None = None
    densify_radius: float = 0.0
    densify_step: float = 0.001
    render_batch: int = 4096
    renderer: str = "field"

    def cache_key_part(self) -> dict:
        """The fields that make the dataset stage's cache key (`rundir.config_key` of this dict
        equals that of the config itself, the fields as a dict either way). The near-bottleneck
        options are left out while they are off (`close_radius` None, `densify_radius` 0, and
        `densify_step` with it), so a run folder made before they existed keeps its key and is
        not re-run: its outputs are what these defaults make."""
        off = {"close_radius"} if self.close_radius is None else set()
        if self.densify_radius == 0:
            off |= {"densify_radius", "densify_step"}
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in off}
