"""Mesh extraction from density fields (marching cubes), cleaning, OBJ export, Chamfer distance."""

from opgen_jax.mesh.extract import (
    MeshReport,
    chamfer_distance,
    default_level,
    export_obj,
    extract_mesh,
    mesh_report,
)

__all__ = [
    "MeshReport",
    "extract_mesh",
    "mesh_report",
    "export_obj",
    "chamfer_distance",
    "default_level",
]
