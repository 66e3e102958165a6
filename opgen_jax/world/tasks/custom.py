"""The import of a user's own mesh file as a grasp-and-lift task (`task=custom task.mesh=<file>`)."""

from __future__ import annotations

import os

import numpy as np
import trimesh

from opgen_jax.errors import AssetError, ConfigError
from opgen_jax.world.mesh_check import check_custom_mesh
from opgen_jax.world.task import PhysicsPart, Task
from opgen_jax.world.tasks.skills import FINGER_MAX_OPENING, TaskSpec, finish_task, grasp_pose

__all__ = ["load_custom_task"]


def _load_mesh(path: str) -> trimesh.Trimesh:
    hint = "export it as a textured OBJ (+MTL + image), GLB or PLY with vertex colours"
    if not os.path.isfile(path):
        raise AssetError(f"task.mesh: file not found: {path!r}; give the path to a mesh file ({hint})")
    try:
        loaded = trimesh.load(path, process=True)
    except Exception as e:  # trimesh raises many types for unreadable files
        raise AssetError(f"task.mesh: cannot read {path!r} as a mesh ({type(e).__name__}: {e}); {hint}") from e
    if isinstance(loaded, trimesh.Scene):
        geoms = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh) and len(g.faces) > 0]
        if not geoms:
            raise AssetError(f"task.mesh: {path!r} contains no triangle geometry; {hint}")
        mesh = geoms[0] if len(geoms) == 1 else trimesh.util.concatenate(geoms)
    elif isinstance(loaded, trimesh.Trimesh):
        mesh = loaded
    else:
        raise AssetError(f"task.mesh: {path!r} holds a {type(loaded).__name__}, not a triangle mesh; {hint}")
    if len(mesh.faces) == 0 or len(mesh.vertices) < 3:
        raise AssetError(f"task.mesh: {path!r} has no faces; {hint}")
    ext = mesh.extents
    if not np.all(np.isfinite(mesh.vertices)) or float(np.max(ext)) <= 0.0:
        raise AssetError(f"task.mesh: {path!r} is degenerate (extents {ext.tolist()}); {hint}")
    return mesh


def load_custom_task(path: str, *, target_size: float = 0.18, up: str = "z",
                     scale: float | None = None, seed: int = 0) -> Task:
    """Imports a user's mesh as a grasp-and-lift task.

    The mesh is rotated so that `up` is world +z, scaled so its largest extent is `target_size`
    (or by `scale` metres per unit), and placed with its bounding-box centre over the origin and
    its lowest point on the table. Its texture or vertex colours are kept.

    Grasp rule: top-down, over the bounding-box centre. The fingers open along the narrowest
    horizontal direction of the object (the short side of the minimum-area rectangle around its
    footprint), so the gripper closes across its thinnest width. The TCP closes `min(2.5 cm, h/2)`
    below the top (h = height); the bottleneck is 10 cm above the top along the vertical, and the
    skill descends, closes and lifts 10 cm. It is a geometric default: objects wider than the
    gripper (8 cm) in every direction, or hollow at the centre, need a hand-made task.

    Args:
      path: mesh file (anything trimesh reads: OBJ+MTL+image, GLB/GLTF, PLY, STL, OFF).
      target_size: largest extent after scaling, metres (ignored when `scale` is given).
      up: the mesh's up axis, "z" or "y" (GLB/GLTF files are y-up by convention).
      scale: metres per mesh unit, overriding `target_size`.
      seed: unused by the geometry; kept for a uniform signature.

    Returns:
      A `Task` named "custom", kind "grasp".

    Raises:
      AssetError: a missing, unreadable, empty or non-mesh file.
      ConfigError: a bad `up` or size.
    """
    del seed
    if up not in ("z", "y"):
        raise ConfigError(f"task.up must be 'z' or 'y', got {up!r}")
    if not (np.isfinite(target_size) and target_size > 0):
        raise ConfigError(f"task.target_size must be a positive number of metres, got {target_size!r}")
    mesh = _load_mesh(os.fspath(path)).copy()
    if up == "y":
        mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    factor = float(scale) if scale is not None else target_size / float(np.max(mesh.extents))
    mesh.apply_scale(factor)
    mesh = check_custom_mesh(mesh, os.fspath(path), scale=scale)
    lo, hi = mesh.bounds
    mesh.apply_translation([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    lo, hi = np.asarray(mesh.bounds)
    height = float(hi[2] - lo[2])
    footprint = np.asarray(mesh.convex_hull.vertices)[:, :2] if len(mesh.vertices) > 3 else mesh.vertices[:, :2]
    T2, rect = trimesh.bounds.oriented_bounds_2D(footprint)
    # T2 maps footprint points into the rectangle's frame; its inverse's columns are the axes.
    axes = np.linalg.inv(T2)[:2, :2]
    narrow = axes[:, int(np.argmin(rect))]
    opening = np.array([narrow[0], narrow[1], 0.0])
    depth = min(0.025, height / 2.0)
    grasp = grasp_pose(approach=(0, 0, -1), opening=opening, tcp=(0.0, 0.0, hi[2] - depth))
    approach = 0.10 + depth
    width = float(np.min(rect))
    ext = hi - lo
    physics = (PhysicsPart("box", tuple(float(v) for v in (ext[0] / 2, ext[1] / 2, ext[2] / 2)),
                           pos=tuple(float(v) for v in (lo + hi) / 2)),)
    success = {"lift_height": 0.05, "hold_s": 5.0, "grasp_width": width,
               "graspable": bool(width <= FINGER_MAX_OPENING)}
    return finish_task(TaskSpec("custom", "grasp", mesh, grasp, approach, 0.10, physics, success, -90.0))

