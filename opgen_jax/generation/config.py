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
    "EscherNetConfig",
    "Zero123ppConfig",
    "PcdConfig",
    "GenerationConfig",
    "METRICS_RENDERERS",
    "SYMMETRIES",
]

METRICS_RENDERERS = ("auto", "nerf", "direct", "none")
SYMMETRIES = ("revolve", "mirror_view", "mirror_side", "none")
ESCHERNET_DATA_TYPES = ("auto", "GSO3D", "GSO100")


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
        conservative (the carve contains the true surface); the default -0.8 carves tighter,
        chosen (with `keep_observed_dilate`) so that the hull's silhouettes near the bottleneck
        match the true object's within 3 % on the six built-in tasks at 64 px, RGB only
        (docs/geometry.md).
      use_depth: also carve free space in front of the observed depth, and keep the voxels
        holding observed depth points (`keep_observed`). Off by default: the paper's method is
        RGB only ("the depth images are only used for another baseline", OP-PCD); the inputs then
        carry no depth at all (`generation.stage.generation_inputs`). On = an RGB-D variant.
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
      keep_observed: after symmetry completion, put back the carved voxels that the inputs saw
        (asymmetric parts, e.g. a handle or a plane's wings): those holding the observed depth
        points with `use_depth`, else (RGB only) those on the raw carve's surface as the inputs'
        cameras see it (its z-buffer at their mask pixels).
      keep_observed_dilate: ... dilated by this many voxels (2: the seen surface keeps its
        thickness through the smoothing, so thin parts such as wings survive).
      revolve_min_fraction: a ring about the axis is kept if at least this fraction of it is
        carved (1 = the intersection over all azimuths).
      axis_search_m: the fitted axis lies within this distance (m) of the centre, per axis.
      fill_rings: unseen vertices take the mean seen colour of their (height, radius) ring about
        the axis ("revolve"); else, and where the ring has no seen vertex, the mean over
        `fill_neighbors` seen vertices within `fill_radius_m` of their mirror image.
      fill_ring_voxels: ring height and width, in voxels.
      fill_neighbors: at most this many seen vertices are averaged (the nearest always is).
      fill_radius_m: radius (m) of that average.
      view_texture: re-colour each rendered view from the input frames that see its surface points,
        weighted by the angle between the viewing rays (`opgen_jax.generation.view_texture`): at an
        input's pose the view is that input's pixels, as a generator conditioned on the frames gives.
      view_sigma_deg: angular width of an input's weight.
      view_max_deg: inputs beyond this angle from the query's ray give no colour.
      view_erode_px: the input masks are eroded by this many pixels before their colours are
        projected (0: a 64 px mug's rim, one or two pixels wide, is kept; raise it for masks that
        bleed into the table).
      view_silhouette: move each rendered view's outline to where the input masks put it, weighted
        by viewing angle as the texture is (`opgen_jax.generation.view_texture.view_silhouetted`):
        at an input's pose the silhouette is that input's mask, not the smoothed hull's.
      view_silhouette_band_px: only pixels this close to the hull's outline can change.
      view_silhouette_sigma_deg: angular width of an input's weight for the outline (narrower than
        the texture's: one input's mask cone is fat away from its own pose).
    """

    resolution: int = 64
    half_size: float = 0.15
    mask_margin_px: float = -0.8
    use_depth: bool = False
    depth_margin: float = 0.01
    symmetry: str = "revolve"
    smooth_sigma: float = 0.8
    color_erode_px: int = 1
    visibility_tol: float = 2.0
    relight: bool = True
    keep_observed: bool = True
    keep_observed_dilate: int = 2
    min_shade: float = 0.3
    revolve_min_fraction: float = 1.0
    axis_search_m: float = 0.04
    fill_rings: bool = True
    fill_ring_voxels: float = 1.0
    fill_neighbors: int = 32
    fill_radius_m: float = 0.02
    view_texture: bool = False
    view_sigma_deg: float = 10.0
    view_max_deg: float = 45.0
    view_erode_px: int = 0
    view_silhouette: bool = False
    view_silhouette_band_px: int = 2
    view_silhouette_sigma_deg: float = 3.0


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
class EscherNetConfig:
    """EscherNet (Kong et al. 2024) run from its own checkout (`opgen_jax.generation.eschernet`).

    Attributes:
      repo: the EscherNet checkout (github.com/kxhit/EscherNet: `eval_eschernet.py`, `6DoF/`).
        Empty = not configured.
      checkpoint: its `--pretrained_model_name_or_path`: a Hugging Face id or a local folder.
      python: the interpreter of EscherNet's (PyTorch) environment; empty = this interpreter.
      device: "cuda:N" (or "N") runs it on GPU N (CUDA_VISIBLE_DEVICES), "cpu" hides the GPUs,
        empty inherits the environment.
      resolution: its `--resolution` (pixels; the training renders are 256).
      focal_px: its focal length at 256 px (`6DoF/dataset.py`: 560 at 512 px); scales with
        `resolution`.
      radius_range: its training camera radii (eval_eschernet.py: "Objaverse training radius
        [1.5, 2.2]"); the poses are scaled so the cameras' distances fill it, log-centred.
      fov_margin: the object's angular radius may fill at most this fraction of the half field of
        view: queries move out until it does; inputs that exceed it are not given to EscherNet.
      data_type: its `--data_type`: "GSO3D" (36 targets per object), "GSO100" (100) or "auto"
        (the one generating the fewest padded views for the number of queries).
      guidance_scale: its `--guidance_scale`.
      output_size: returned views are resized to this many pixels (the intrinsics scale with them);
        None keeps `resolution`.
      background_threshold: pixels with all channels at or above this are its white background.
      timeout_s: seconds before the run is killed.
      extra_args: further arguments for eval_eschernet.py.
    """

    repo: str = ""
    checkpoint: str = "kxic/eschernet-6dof"
    python: str = ""
    device: str = ""
    resolution: int = 256
    focal_px: float = 280.0
    radius_range: tuple[float, float] = (1.5, 2.2)
    fov_margin: float = 0.9
    data_type: str = "auto"
    guidance_scale: float = 3.0
    output_size: int | None = None
    background_threshold: int = 250
    timeout_s: float = 7200.0
    extra_args: list[str] = dataclasses.field(default_factory=list)

    def validate(self) -> None:
        """Raises ConfigError naming the first out-of-range option."""
        if self.resolution < 8 or self.resolution % 8:
            raise ConfigError(f"generator.eschernet.resolution must be a positive multiple of 8, got {self.resolution}")
        if not self.focal_px > 0:
            raise ConfigError(f"generator.eschernet.focal_px must be positive, got {self.focal_px}")
        lo, hi = self.radius_range
        if not 0 < lo <= hi:
            raise ConfigError(f"generator.eschernet.radius_range must satisfy 0 < lo <= hi, got {list(self.radius_range)}")
        if not 0 < self.fov_margin <= 1:
            raise ConfigError(f"generator.eschernet.fov_margin must be in (0, 1], got {self.fov_margin}")
        if self.data_type not in ESCHERNET_DATA_TYPES:
            raise ConfigError(f"generator.eschernet.data_type={self.data_type!r}; valid: {', '.join(ESCHERNET_DATA_TYPES)}")
        if self.output_size is not None and self.output_size < 1:
            raise ConfigError(f"generator.eschernet.output_size must be >= 1 or null, got {self.output_size}")


@dataclasses.dataclass
class Zero123ppConfig:
    """Zero123++ v1.2 (Shi et al. 2023) through its diffusers pipeline (`opgen_jax.generation.zero123pp`).

    Attributes:
      model: the base model (Hugging Face id or local folder).
      custom_pipeline: its diffusers custom pipeline (id, or a folder with its `pipeline.py`).
      python: the interpreter of its (PyTorch) environment; empty = this interpreter.
      device: torch device of the pipeline ("cuda:0", "cpu").
      steps: denoising steps (its README: 28 usually, 75-100 for fine detail).
      guidance_scale: its pipeline's default 4.0.
      n_runs: input frames it is run on (one image each, its six views around each); the frames
        where the object is largest without touching the border go first.
      input_fill: the object's bounding circle spans this fraction of the input square (its demo's
        "Rescale" step centres the object at 0.75 of the square).
      azimuths_deg, elevations_deg, fov_deg: its fixed output cameras (README, v1.2): azimuths
        relative to the input view, absolute elevations, field of view.
      tile: pixels of each of the 3 x 2 output tiles (its 640 x 960 grid, row by row).
      background_tolerance: pixels within this of its grey background (127) in every channel are
        background.
      output_size: returned views are resized to this many pixels; None keeps `tile`.
      timeout_s: seconds before a run is killed.
    """

    model: str = "sudo-ai/zero123plus-v1.2"
    custom_pipeline: str = "sudo-ai/zero123plus-pipeline"
    python: str = ""
    device: str = "cuda:0"
    steps: int = 28
    guidance_scale: float = 4.0
    n_runs: int = 1
    input_fill: float = 0.75
    azimuths_deg: tuple[float, ...] = (30.0, 90.0, 150.0, 210.0, 270.0, 330.0)
    elevations_deg: tuple[float, ...] = (20.0, -10.0, 20.0, -10.0, 20.0, -10.0)
    fov_deg: float = 30.0
    tile: int = 320
    background_tolerance: int = 6
    output_size: int | None = None
    timeout_s: float = 3600.0

    def validate(self) -> None:
        """Raises ConfigError naming the first out-of-range option."""
        if len(self.azimuths_deg) != 6 or len(self.elevations_deg) != 6:
            raise ConfigError("generator.zero123pp.azimuths_deg and elevations_deg must have 6 entries (its 3 x 2 grid)")
        if not 0 < self.input_fill <= 1:
            raise ConfigError(f"generator.zero123pp.input_fill must be in (0, 1], got {self.input_fill}")
        if not 0 < self.fov_deg < 180:
            raise ConfigError(f"generator.zero123pp.fov_deg must be in (0, 180), got {self.fov_deg}")
        if self.n_runs < 1 or self.steps < 1 or self.tile < 8:
            raise ConfigError("generator.zero123pp.n_runs and steps must be >= 1, tile >= 8")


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
      generator: a registered generator name (`generation.registry.generator_names()`): oracle,
        scan, hull, external, eschernet, zero123pp, partial, pcd.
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
      oracle, hull, external, eschernet, zero123pp, pcd: per-generator options.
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
    eschernet: EscherNetConfig = dataclasses.field(default_factory=EscherNetConfig)
    zero123pp: Zero123ppConfig = dataclasses.field(default_factory=Zero123ppConfig)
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
