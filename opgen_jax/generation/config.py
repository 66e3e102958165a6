"""Typed configs of the novel-view generation stage and its six generators (docs/architecture.md §5).

Defaults are the paper's scale (5 inputs, 100 spiral queries, a ~600-view scan). Smoke-sized
values (CI, a laptop CPU): `GenerationConfig(n_queries=24, scan=ScanConfig(n_rings=3, per_ring=16),
metric_rings=2, metric_per_ring=12, hull=HullConfig(resolution=40))`.
"""

from __future__ import annotations

import dataclasses

from opgen_jax.errors import ConfigError

__all__ = [
    "OracleConfig",
    "ScanConfig",
    "HullConfig",
    "ExternalConfig",
    "PcdConfig",
    "GenerationConfig",
    "METRICS_RENDERERS",
    "SYMMETRIES",
]

METRICS_RENDERERS = ("auto", "nerf", "direct", "none")
SYMMETRIES = ("revolve", "mirror_view", "mirror_side", "none")


@dataclasses.dataclass
class OracleConfig:
    """Ground-truth renders at the query poses, degraded in a controlled way.

    Each degradation is `level` times its per-level amount, so `level = 0` is a perfect generator
    and quality falls monotonically with `level` (the SSIM-vs-success sweep of paper Fig. 6).

    Attributes:
      level: degradation level (>= 0); 0 = exact GT renders.
      blur_sigma: Gaussian blur sigma (pixels) per level.
      noise_std: i.i.d. Gaussian pixel noise std (in 0-255 units) per level.
      color_shift: std of a per-view RGB offset (0-255 units) per level: inconsistent colour
        between views, as generative models produce.
      jitter_deg: max rotation error (degrees) of the rendered pose vs the reported pose, per level.
      jitter_m: std of the position error (metres) per axis, per level.
    """

    level: float = 0.0
    blur_sigma: float = 0.6
    noise_std: float = 6.0
    color_shift: float = 8.0
    jitter_deg: float = 1.5
    jitter_m: float = 0.003


@dataclasses.dataclass
class ScanConfig:
    """The full hemispherical GT scan (the Upper Bound's data, paper §IV: ~600 views).

    Attributes:
      n_rings: rings of constant elevation.
      per_ring: cameras per ring (evenly spaced azimuths, alternate rings offset by half a step).
      elevation_deg: (lowest, highest) ring elevation above the object centre, degrees.
    """

    n_rings: int = 6
    per_ring: int = 100
    elevation_deg: tuple[float, float] = (10.0, 75.0)


@dataclasses.dataclass
class HullConfig:
    """Space carving + symmetry completion from the input frames (the default generator).

    Attributes:
      resolution: voxels per axis of the carving grid.
      half_size: half edge (m) of the workspace cube around the object centre that bounds the
        carve (the workspace prior); nothing below the table (z < 0) is kept either.
      mask_margin_px: extra tolerance (pixels) of the mask test: a voxel survives a view if its
        projected footprint, plus half a pixel diagonal, plus this, reaches the mask. 0 is
        conservative (the carve contains the true surface); the default -0.4 carves tighter,
        which halves the Chamfer distance and raises SSIM at 48-64 px, with the surface then
        lying on the carve's boundary voxels rather than strictly inside them.
      use_depth: also carve free space in front of the observed depth (RGB-D inputs).
      depth_margin: voxels are free only if they lie this far (m) in front of the observed surface.
      symmetry: "revolve" keeps the solid of revolution about a fitted vertical axis made of the
        rings (one voxel wide) filled all round (the seen side bounds the unseen one);
        "mirror_view" intersects the carve with its mirror image through the vertical plane
        through the object centre facing the mean input view direction (the well-observed front
        bounds the unseen back); "mirror_side" mirrors through the vertical plane that contains the
        mean view direction (left-right); "none" keeps the raw carve.
      smooth_sigma: Gaussian smoothing (voxels) of the occupancy before marching cubes.
      color_erode_px: masks are eroded by this many pixels when sampling colours, so the table
        never bleeds into the object's colour at silhouette edges.
      visibility_tol: a vertex is visible in a view if its depth is within this many voxel sizes
        of the z-buffer of the hull itself.
      relight: de-shade the input colours by the hull's own shading (albedo) and render under the
        scene's light, as the GT renders; False bakes the inputs' shading and renders unlit.
      min_shade: floor of the hull's shading when de-shading (bounds the albedo of dark pixels).
      keep_observed: after symmetry completion, put back the carved voxels that hold observed
        depth points (asymmetric parts the inputs saw, e.g. a handle).
      keep_observed_dilate: ... dilated by this many voxels.
      revolve_min_fraction: a ring about the axis is kept if at least this fraction of it is
        carved (1 = the intersection over all azimuths).
      axis_search_m: the fitted axis lies within this distance (m) of the centre, per axis.
      fill_rings: unseen vertices take the mean seen colour of their (height, radius) ring about
        the axis ("revolve"); else, and where the ring has no seen vertex, the mean over
        `fill_neighbors` seen vertices within `fill_radius_m` of their mirror image.
      fill_ring_voxels: ring height and width, in voxels.
      fill_neighbors: at most this many seen vertices are averaged (the nearest always is).
      fill_radius_m: radius (m) of that average.
    """

    resolution: int = 64
    half_size: float = 0.15
    mask_margin_px: float = -0.4
    use_depth: bool = True
    depth_margin: float = 0.01
    symmetry: str = "revolve"
    smooth_sigma: float = 0.8
    color_erode_px: int = 1
    visibility_tol: float = 2.0
    relight: bool = True
    keep_observed: bool = True
    keep_observed_dilate: int = 1
    min_shade: float = 0.3
    revolve_min_fraction: float = 1.0
    axis_search_m: float = 0.04
    fill_rings: bool = True
    fill_ring_voxels: float = 1.0
    fill_neighbors: int = 32
    fill_radius_m: float = 0.02


@dataclasses.dataclass
class ExternalConfig:
    """An outside generator (EscherNet, Zero123, ...) run through the folder + command protocol.

    Attributes:
      command: argument list; `{in_dir}` and `{out_dir}` are replaced by the folders (see
        `opgen_jax.generation.external`). Empty = not configured.
      timeout_s: seconds before the command is killed.
      background_threshold: without an alpha channel or masks/, pixels with all channels at or
        above this value count as (white) background.
    """

    command: list[str] = dataclasses.field(default_factory=list)
    timeout_s: float = 3600.0
    background_threshold: int = 250


@dataclasses.dataclass
class PcdConfig:
    """RGB-D point cloud from the input frames, splatted into the queries (OP-PCD).

    Attributes:
      k_neighbors: neighbours of the statistical outlier test.
      std_ratio: a point is an outlier if its mean k-NN distance exceeds mean + std_ratio * std.
      splat_radius_px: each point covers the (2r+1)^2 pixel square around its projection.
    """

    k_neighbors: int = 8
    std_ratio: float = 2.0
    splat_radius_px: int = 1


@dataclasses.dataclass
class GenerationConfig:
    """The generation stage: inputs, queries, generator, and how its quality is measured.

    Attributes:
      generator: one of oracle, scan, hull, external, partial, pcd.
      n_inputs: demo frames given to the generator (paper: 5), spread over the motion phase.
      n_queries: spiral query poses (paper: 100).
      spiral_turns: turns of the Archimedean spiral.
      min_elevation_deg: elevation of the spiral's first (lowest) pose, degrees.
      max_elevation_deg: elevation of its last (highest) pose.
      radius: camera distance (m) to the object centre for the spiral and scans; None = the median
        distance of the input cameras.
      scan: the UB full scan.
      metrics_renderer: how metrics render the generated object along the GT scan: "nerf" (fit
        the radiance field to the generated views), "direct" (the generator renders the scan poses
        itself; a generator tied to its own views answers with the nearest one), "auto" (nerf when
        the nerf module is importable, else direct), "none" (no metrics).
      metric_rings: rings of the GT evaluation scan.
      metric_per_ring: cameras per ring of the GT evaluation scan.
      n_azimuth_bins: azimuth bins of the metrics, bin 0 centred on the demo's view direction.
      background: RGB in [0, 1] composited behind the object for metrics and figures.
      oracle, hull, external, pcd: per-generator options.
    """

    generator: str = "hull"
    n_inputs: int = 5
    n_queries: int = 100
    spiral_turns: float = 4.0
    min_elevation_deg: float = 10.0
    max_elevation_deg: float = 75.0
    radius: float | None = None
    scan: ScanConfig = dataclasses.field(default_factory=ScanConfig)
    metrics_renderer: str = "auto"
    metric_rings: int = 4
    metric_per_ring: int = 36
    n_azimuth_bins: int = 8
    background: tuple[float, float, float] = (1.0, 1.0, 1.0)
    oracle: OracleConfig = dataclasses.field(default_factory=OracleConfig)
    hull: HullConfig = dataclasses.field(default_factory=HullConfig)
    external: ExternalConfig = dataclasses.field(default_factory=ExternalConfig)
    pcd: PcdConfig = dataclasses.field(default_factory=PcdConfig)

    def validate(self) -> None:
        """Raises ConfigError naming the first out-of-range option."""
        if self.n_inputs < 1:
            raise ConfigError(f"generation.n_inputs must be >= 1, got {self.n_inputs}")
        if self.n_queries < 1:
            raise ConfigError(f"generation.n_queries must be >= 1, got {self.n_queries}")
        if self.metrics_renderer not in METRICS_RENDERERS:
            raise ConfigError(
                f"generation.metrics_renderer={self.metrics_renderer!r}; valid: {', '.join(METRICS_RENDERERS)}"
            )
        if self.hull.symmetry not in SYMMETRIES:
            raise ConfigError(f"generation.hull.symmetry={self.hull.symmetry!r}; valid: {', '.join(SYMMETRIES)}")
        if not -90.0 < self.min_elevation_deg <= self.max_elevation_deg < 90.0:
            raise ConfigError(
                "generation.min_elevation_deg/max_elevation_deg must satisfy -90 < min <= max < 90, got "
                f"{self.min_elevation_deg}, {self.max_elevation_deg}"
            )
        if self.radius is not None and not self.radius > 0:
            raise ConfigError(f"generation.radius must be positive metres or null, got {self.radius}")
        if self.n_azimuth_bins < 1:
            raise ConfigError(f"generation.n_azimuth_bins must be >= 1, got {self.n_azimuth_bins}")
        if self.oracle.level < 0:
            raise ConfigError(f"generation.oracle.level must be >= 0, got {self.oracle.level}")
        if self.hull.resolution < 8:
            raise ConfigError(f"generation.hull.resolution must be >= 8, got {self.hull.resolution}")
