"""Start poses on a shell around the object, the wrist camera looking at the object centre."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np

from opgen_jax.atg.vrf import refocus
from opgen_jax.errors import ConfigError
from opgen_jax.geometry import look_at, perturb_rotation
from opgen_jax.world.task import Task, Workspace, default_T_eef_cam

__all__ = ["sample_starts", "azimuth_window"]


def azimuth_window(centre_deg: float, half_width_deg: float) -> tuple[float, float]:
    """(lo, hi) azimuth range of `centre ± half_width` degrees, for `sample_starts`."""
    return (centre_deg - half_width_deg, centre_deg + half_width_deg)


def sample_starts(
    key: jax.Array,
    task_or_workspace: Task | Workspace,
    n: int,
    *,
    object_center=None,
    azimuth_range_deg: tuple[float, float] = (0.0, 360.0),
    radius: tuple[float, float] | None = None,
    elevation_deg: tuple[float, float] | None = None,
    perturb_deg: float = 5.0,
    T_eef_cam=None,
) -> jax.Array:
    """Samples EEF start poses on a shell around the object centre.

    Positions are uniform in azimuth, radius and shell area (uniform in sin(elevation)). Each
    orientation makes the wrist camera look exactly at the object centre with the world up shown
    upwards, then is rotated by a random rotation of at most `perturb_deg`.

    Args:
      key: PRNG key.
      task_or_workspace: a `Task` (workspace and object centre from it) or a `Workspace`.
      n: number of poses.
      object_center: `(3,)` centre; required with a `Workspace`, overrides the task's.
      azimuth_range_deg: (lo, hi) degrees about +z from +x; (0, 360) is the full circle.
      radius, elevation_deg: (min, max) overrides of the workspace ranges (m, degrees).
      perturb_deg: largest orientation perturbation, degrees.
      T_eef_cam: `(7,)` camera calibration, default `default_T_eef_cam()`.

    Returns:
      `(n, 7)` wxyz_xyz `T_world_eef`.
    """
    if isinstance(task_or_workspace, Task):
        ws = task_or_workspace.workspace
        centre = task_or_workspace.object_center if object_center is None else object_center
    else:
        ws = task_or_workspace
        centre = object_center
    if centre is None:
        raise ConfigError("sample_starts: pass object_center=(x, y, z) together with a Workspace")
    radius = ws.radius if radius is None else radius
    elevation_deg = ws.elevation_deg if elevation_deg is None else elevation_deg
    lo, hi = azimuth_range_deg
    if not (hi > lo and hi - lo <= 360.0 + 1e-9):
        raise ConfigError(f"atg.azimuth_range_deg must satisfy lo < hi <= lo + 360, got {azimuth_range_deg}")
    if not (0 < radius[0] <= radius[1]):
        raise ConfigError(f"atg.radius must satisfy 0 < min <= max, got {radius}")
    if not (-90 <= elevation_deg[0] <= elevation_deg[1] <= 90):
        raise ConfigError(f"atg.elevation_deg must satisfy -90 <= min <= max <= 90, got {elevation_deg}")
    T_ec = jnp.asarray(default_T_eef_cam() if T_eef_cam is None else T_eef_cam, jnp.float32)
    centre = jnp.asarray(np.asarray(centre), jnp.float32)
    ranges = jnp.asarray(
        [lo, hi, radius[0], radius[1], np.sin(np.deg2rad(elevation_deg[0])), np.sin(np.deg2rad(elevation_deg[1]))],
        jnp.float32,
    )
    return _sample(key, centre, ranges, jnp.asarray(perturb_deg, jnp.float32), T_ec, n)


@functools.partial(jax.jit, static_argnames=("n",))
def _sample(key, centre, ranges, perturb_deg, T_eef_cam, n: int):
    k_az, k_r, k_el, k_rot = jax.random.split(key, 4)
    az = jnp.deg2rad(jax.random.uniform(k_az, (n,), minval=ranges[0], maxval=ranges[1]))
    r = jax.random.uniform(k_r, (n,), minval=ranges[2], maxval=ranges[3])
    sin_el = jax.random.uniform(k_el, (n,), minval=ranges[4], maxval=ranges[5])
    cos_el = jnp.sqrt(1.0 - sin_el**2)
    offset = jnp.stack([cos_el * jnp.cos(az), cos_el * jnp.sin(az), sin_el], axis=-1)
    pos = centre + r[:, None] * offset
    # The OpenCV look-at frame doubles as an EEF frame (camera z ~ EEF z, camera y ~ EEF y); the
    # camera's offset from the TCP is then corrected exactly by the re-focus.
    T0 = jaxlie.SE3.from_rotation_and_translation(look_at(pos, centre).rotation(), pos)
    T = refocus(T0, centre, jaxlie.SE3(T_eef_cam))
    return perturb_rotation(k_rot, T, perturb_deg).wxyz_xyz
