"""A contact sheet of ground-truth renders of the tasks, for a visual check of their assets."""

from __future__ import annotations

import numpy as np

from opgen_jax.world.tasks.registry import TASK_NAMES, get_task

__all__ = ["contact_sheet"]


def contact_sheet(names=TASK_NAMES, *, size: int = 128, elevation_deg: float = 35.0,
                  distance: float = 0.5, device: str | None = None) -> np.ndarray:
    """GT renders of tasks for a visual check: one row per task, four views 90 degrees apart
    starting at the demo azimuth, then the wrist camera at the bottleneck.

    Args:
      names: task names.
      size: tile side in pixels.
      elevation_deg: elevation of the four orbit views.
      distance: orbit radius around the object centre, m.
      device: warp device (default: CUDA if available).

    Returns:
      `(len(names) * size, 5 * size, 3)` uint8 image.
    """
    import jax.numpy as jnp
    import jaxlie

    from opgen_jax.geometry import Cameras, Intrinsics, look_at
    from opgen_jax.world.render import build_scene, render
    from opgen_jax.world.task import default_T_eef_cam

    rows = []
    for name in names:
        task = get_task(name)
        c = np.asarray(task.object_center)
        el = np.radians(elevation_deg)
        az = np.radians(task.workspace.demo_azimuth_deg + 90.0 * np.arange(4))
        eyes = c + distance * np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az),
                                        np.full(4, np.sin(el))], axis=1)
        orbit = look_at(jnp.asarray(eyes), jnp.asarray(np.broadcast_to(c, (4, 3)))).wxyz_xyz
        wrist = (jaxlie.SE3(jnp.asarray(task.bottleneck, jnp.float32))
                 @ jaxlie.SE3(jnp.asarray(default_T_eef_cam(), jnp.float32))).wxyz_xyz[None]
        scene = build_scene(task.mesh, device=device)
        a = render(scene, Cameras(poses=orbit, intrinsics=Intrinsics.from_fov(40.0, size, size))).rgb
        b = render(scene, Cameras(poses=wrist, intrinsics=Intrinsics.from_fov(70.0, size, size))).rgb
        rows.append(np.concatenate([*a, b[0]], axis=1))
    return np.concatenate(rows, axis=0)
