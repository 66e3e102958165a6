"""Hash-grid radiance field (Instant-NGP style) in pure JAX: fit, render, density, save/load."""

from opgen_jax.nerf.config import NerfConfig
from opgen_jax.nerf.encoding import hash_encode, level_resolutions
from opgen_jax.nerf.field import Field, density, init_field, radiance
from opgen_jax.nerf.io import load_field, save_field
from opgen_jax.nerf.render import (
    composite,
    distortion_loss,
    ray_aabb,
    render,
    render_rays,
    to_uint8,
    volume_weights,
)
from opgen_jax.nerf.train import TrainState, fit, ray_data, train_chunk, train_init

__all__ = [
    "NerfConfig",
    "Field",
    "TrainState",
    "fit",
    "render",
    "render_rays",
    "density",
    "radiance",
    "init_field",
    "save_field",
    "load_field",
    "to_uint8",
    "hash_encode",
    "level_resolutions",
    "composite",
    "volume_weights",
    "distortion_loss",
    "ray_aabb",
    "ray_data",
    "train_init",
    "train_chunk",
]
