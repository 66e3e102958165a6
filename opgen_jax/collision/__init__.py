"""Collision: warp SDF baking and exact queries, a differentiable JAX SDF lookup, EEF spheres."""

from opgen_jax.collision._warp_sdf import WarpMesh, default_device
from opgen_jax.collision.config import EEFSpheresConfig, SDFConfig
from opgen_jax.collision.sdf import SDFGrid, bake_sdf, query_sdf, sdf_lookup, sphere_clearance
from opgen_jax.collision.spheres import EEFSpheres, eef_sphere_centres, eef_spheres

__all__ = [
    "WarpMesh",
    "default_device",
    "EEFSpheresConfig",
    "SDFConfig",
    "SDFGrid",
    "bake_sdf",
    "query_sdf",
    "sdf_lookup",
    "sphere_clearance",
    "EEFSpheres",
    "eef_sphere_centres",
    "eef_spheres",
]
