"""What the generator twins render: the true object, from the twin's "weights" argument."""

import os
from pathlib import Path

import numpy as np


def load_object(spec: str):
    """The true object's mesh with its bounding box centred at the origin (as Objaverse renders are).

    `spec`: a mesh file, a folder holding one, or `task:<name>[:<seed>]` (an opgen_jax task's object);
    anything else (e.g. a real model's Hugging Face id) means `$OPGEN_TWIN_TASK`, default `task:mug:0`.
    """
    import trimesh

    p = Path(spec)
    if p.is_dir():
        found = [f for ext in ("obj", "ply", "glb", "stl") for f in sorted(p.glob(f"*.{ext}"))]
        if not found:
            raise SystemExit(f"twin: no mesh in {p}")
        p = found[0]
    if p.is_file():
        mesh = trimesh.load(str(p), force="mesh", process=False)
    else:
        if not spec.startswith("task:"):
            spec = os.environ.get("OPGEN_TWIN_TASK", "task:mug:0")
        from opgen_jax.world.tasks import get_task

        parts = spec.split(":")
        mesh = get_task(parts[1], seed=int(parts[2]) if len(parts) > 2 else 0).mesh.copy()
    mesh.apply_translation(-np.asarray(mesh.bounds, np.float64).mean(axis=0))
    return mesh


def orbit_cameras(az_rad, el_rad, distance: float, fov_deg: float, size: int):
    """opgen_jax cameras on a sphere about the origin looking at it, no roll (world +z up)."""
    from opgen_jax.generation.spiral import cameras_on_sphere
    from opgen_jax.geometry import Intrinsics

    return cameras_on_sphere(np.zeros(3), distance, np.asarray(az_rad, np.float64), np.asarray(el_rad, np.float64),
                             Intrinsics.from_fov(fov_deg, size, size))
