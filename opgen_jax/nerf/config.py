"""Typed configuration of the hash-grid radiance field, its ray marcher and its trainer."""

from __future__ import annotations

import dataclasses

from opgen_jax.errors import ConfigError

__all__ = ["NerfConfig"]


@dataclasses.dataclass(frozen=True)
class NerfConfig:
    """Instant-NGP-style radiance field inside an axis-aligned box around the object.

    Defaults are the paper/GPU scale. `NerfConfig.smoke()` is the CPU/CI preset (8 levels, 2^14
    table, finest 256, 32^3 occupancy grid, 2048 rays x 32 samples per step, 600 steps).

    The config is frozen (hashable) because it is a static field of `Field` and a static argument
    of the jitted training and rendering functions.

    Attributes:
      center: world centre of the scene box, metres.
      half_size: half edge length of the (cubic) scene box, metres. Rays are clipped to the box;
        everything outside it (the table, the robot) is background.
      n_levels: hash-grid levels L.
      n_features: features per level F.
      log2_table_size: log2 of the hash table size T per level.
      base_resolution: coarsest grid resolution N_min (cells across the box).
      finest_resolution: finest grid resolution N_max (cells across the box). Instant-NGP uses
        2048 x aabb_scale; our box is tight around the object, so 2048 across the box.
      hidden_dim: width of the density and colour MLPs.
      n_geo_features: geometric features passed from the density MLP to the colour MLP.
      view_dependent: feed spherical harmonics (degree 4) of the view direction to the colour
        MLP. False (diffuse world) is the default: the GT renderer is Lambertian.
      compute_dtype: "float32" or "bfloat16" for the table gather and the MLPs (parameters and
        optimiser state stay float32).
      occ_resolution: occupancy grid cells per axis.
      occ_march_samples: coarse segments per ray on which the occupancy grid is tested.
      occ_alpha_threshold: a cell is occupied if the opacity of its density over one cell edge
        exceeds this.
      occ_decay: EMA decay of the occupancy density (Instant-NGP: 0.95).
      occ_update_every: steps between occupancy updates.
      occ_warmup_steps: steps during which every cell counts as occupied.
      n_samples: fixed number of network samples per ray (training and rendering).
      sample_power: samples are spread over the occupied part of the ray with edges at
        (k / n_samples)^p; p > 1 puts more of them where the ray enters occupied space.
      background: constant background colour (RGB in [0, 1]) composited behind the field.
      batch_rays: rays per training step.
      n_steps: training steps.
      steps_per_chunk: steps per jitted `lax.scan` chunk (the progress bar ticks per chunk).
      lr: Adam learning rate.
      adam_eps: Adam epsilon (Instant-NGP: 1e-15).
      lr_decay_rate: exponential decay factor reached after `lr_decay_steps`.
      lr_decay_steps: steps over which the learning rate decays by `lr_decay_rate`.
      mask_weight: weight of the alpha-vs-mask binary cross-entropy.
      distortion_weight: weight of the mip-NeRF 360 distortion loss (distances in box units);
        sharpens the surface of smooth, weakly textured objects. 0 disables it.
    """

    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    half_size: float = 0.15
    n_levels: int = 16
    n_features: int = 2
    log2_table_size: int = 19
    base_resolution: int = 16
    finest_resolution: int = 2048
    hidden_dim: int = 64
    n_geo_features: int = 15
    view_dependent: bool = False
    compute_dtype: str = "float32"
    occ_resolution: int = 64
    occ_march_samples: int = 128
    occ_alpha_threshold: float = 0.01
    occ_decay: float = 0.95
    occ_update_every: int = 16
    occ_warmup_steps: int = 128
    n_samples: int = 32
    sample_power: float = 1.0
    background: tuple[float, float, float] = (0.0, 0.0, 0.0)
    batch_rays: int = 8192
    n_steps: int = 1000
    steps_per_chunk: int = 100
    lr: float = 1e-2
    adam_eps: float = 1e-15
    lr_decay_rate: float = 0.1
    lr_decay_steps: int = 2000
    mask_weight: float = 0.1
    distortion_weight: float = 0.1

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", tuple(float(c) for c in self.center))
        object.__setattr__(self, "background", tuple(float(c) for c in self.background))
        self.validate()

    def validate(self) -> None:
        """Raise ConfigError naming the first out-of-range option."""
        checks = [
            ("nerf.half_size", self.half_size > 0, "must be > 0 (metres)"),
            ("nerf.n_levels", self.n_levels >= 1, "must be >= 1"),
            ("nerf.n_features", self.n_features >= 1, "must be >= 1"),
            ("nerf.log2_table_size", 4 <= self.log2_table_size <= 30, "must be in [4, 30]"),
            ("nerf.base_resolution", self.base_resolution >= 2, "must be >= 2"),
            ("nerf.finest_resolution", self.finest_resolution >= self.base_resolution,
             "must be >= nerf.base_resolution"),
            ("nerf.compute_dtype", self.compute_dtype in ("float32", "bfloat16"),
             "must be 'float32' or 'bfloat16'"),
            ("nerf.occ_resolution", self.occ_resolution >= 2, "must be >= 2"),
            ("nerf.occ_march_samples", self.occ_march_samples >= 2, "must be >= 2"),
            ("nerf.n_samples", self.n_samples >= 2, "must be >= 2"),
            ("nerf.sample_power", 0.25 <= self.sample_power <= 4.0, "must be in [0.25, 4]"),
            ("nerf.batch_rays", self.batch_rays >= 1, "must be >= 1"),
            ("nerf.n_steps", self.n_steps >= 0, "must be >= 0"),
            ("nerf.steps_per_chunk", self.steps_per_chunk >= 1, "must be >= 1"),
            ("nerf.occ_decay", 0.0 <= self.occ_decay < 1.0, "must be in [0, 1)"),
            ("nerf.occ_update_every", self.occ_update_every >= 1, "must be >= 1"),
            ("nerf.center", len(self.center) == 3, "must have 3 entries"),
            ("nerf.background", len(self.background) == 3, "must have 3 entries (RGB)"),
        ]
        for name, ok, msg in checks:
            if not ok:
                raise ConfigError(f"{name} = {getattr(self, name.split('.')[1])!r} {msg}")

    @classmethod
    def smoke(cls, **overrides) -> NerfConfig:
        """CPU/CI preset: small table and grid, few steps; overrides replace any field."""
        base = dict(
            n_levels=8, log2_table_size=14, base_resolution=16, finest_resolution=256,
            hidden_dim=32, occ_resolution=32, occ_march_samples=64, occ_warmup_steps=64,
            n_samples=32, batch_rays=2048, n_steps=600, steps_per_chunk=50,
            lr_decay_steps=1000,
        )
        base.update(overrides)
        return cls(**base)

    def replace(self, **changes) -> NerfConfig:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> NerfConfig:
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ConfigError(f"unknown nerf option(s) {unknown}; valid: {sorted(names)}")
        d = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
        return cls(**d)
