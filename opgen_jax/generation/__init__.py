"""Novel-view generators behind one protocol, input-frame selection, spiral queries and view metrics."""

from opgen_jax.generation.config import (
    EscherNetConfig,
    ExternalConfig,
    GenerationConfig,
    HullConfig,
    OracleConfig,
    PcdConfig,
    ScanConfig,
    Zero123ppConfig,
)
from opgen_jax.generation.metrics import psnr, ssim, view_metrics
from opgen_jax.generation.protocol import Generator, composite, nearest_views
from opgen_jax.generation.registry import generator_names, get_generator, register_generator
from opgen_jax.generation.select import input_views, select_input_frames
from opgen_jax.generation.spiral import azimuth_deg, mean_azimuth_deg, ring_scan, spiral_queries
from opgen_jax.generation.stage import load_views, run_generation, save_views

__all__ = [
    "EscherNetConfig",
    "Zero123ppConfig",
    "ExternalConfig",
    "GenerationConfig",
    "HullConfig",
    "OracleConfig",
    "PcdConfig",
    "ScanConfig",
    "Generator",
    "register_generator",
    "get_generator",
    "generator_names",
    "composite",
    "nearest_views",
    "select_input_frames",
    "input_views",
    "spiral_queries",
    "ring_scan",
    "azimuth_deg",
    "mean_azimuth_deg",
    "view_metrics",
    "psnr",
    "ssim",
    "run_generation",
    "save_views",
    "load_views",
]
