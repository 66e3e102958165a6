"""The task registry: one builder per built-in task, by name, and `get_task`.

A builder takes `(scale, seed)` and returns a `TaskSpec` (`skills.py`); `get_task` turns it into a
`Task`. To add a task, write `world/tasks/<name>.py` with a `build` function and add it to
`BUILDERS` below: the registry is this one dict, and its order is `TASK_NAMES`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from opgen_jax.errors import ConfigError
from opgen_jax.world.task import Task
from opgen_jax.world.tasks import bin as bin_task
from opgen_jax.world.tasks import coffee_pot, drill, fryer, mug, plane
from opgen_jax.world.tasks.custom import load_custom_task
from opgen_jax.world.tasks.skills import TaskSpec, finish_task

__all__ = ["BUILDERS", "TASK_NAMES", "get_task"]

BUILDERS: dict[str, Callable[[float, int], TaskSpec]] = {
    "drill": drill.build,
    "mug": mug.build,
    "plane": plane.build,
    "coffee_pot": coffee_pot.build,
    "bin": bin_task.build,
    "fryer": fryer.build,
}

TASK_NAMES = tuple(BUILDERS)


def get_task(name: str, *, mesh_path: str | None = None, scale: float | None = None,
             seed: int = 0, up: str = "z") -> Task:
    """Builds a task by name.

    Args:
      name: one of `TASK_NAMES`, or "custom" (needs `mesh_path`).
      mesh_path: the mesh file of a custom task (OBJ+MTL+texture, GLB/GLTF, PLY, ...).
      scale: built-in tasks: uniform size factor of the object (default 1; the approach and lift
        distances stay as they are). Custom: metres per mesh unit (default: fit 0.18 m).
      seed: seed of the colour grain (geometry and poses do not depend on it).
      up: custom only: the mesh file's up axis, "z" or "y" (see `load_custom_task`).

    Returns:
      The `Task`; the same arguments give identical arrays.

    Raises:
      ConfigError: unknown name, a missing `mesh_path` for "custom", or a bad `scale`.
      AssetError: an unreadable custom mesh (see `load_custom_task`).
    """
    if scale is not None and not (np.isfinite(scale) and scale > 0):
        raise ConfigError(f"task.scale must be a positive number, got {scale!r}")
    if name == "custom":
        if not mesh_path:
            raise ConfigError("task=custom needs a mesh file: add task.mesh=<path to .obj/.glb/.ply>")
        return load_custom_task(mesh_path, scale=scale, up=up)
    if name not in BUILDERS:
        valid = ", ".join(TASK_NAMES + ("custom",))
        raise ConfigError(f"unknown task {name!r}; valid task names: {valid}")
    if mesh_path:
        raise ConfigError(f"task.mesh is only used with task=custom, not task={name}")
    s = 1.0 if scale is None else float(scale)
    return finish_task(BUILDERS[name](s, int(seed)))
