"""The end-effector's collision model: spheres fixed in the EEF frame."""

from __future__ import annotations

import flax.struct
import jax
import jax.numpy as jnp
import jaxlie

from opgen_jax.collision.config import EEFSpheresConfig
from opgen_jax.errors import ConfigError

__all__ = ["EEFSpheres", "eef_spheres", "eef_sphere_centres"]


@flax.struct.dataclass
class EEFSpheres:
    """Collision spheres of the end-effector.

    Attributes:
      centres: `(S, 3)` centres in the EEF frame, m.
      radii: `(S,)` radii, m.
    """

    centres: jax.Array
    radii: jax.Array

    @property
    def num(self) -> int:
        return int(self.radii.shape[0])


def eef_spheres(cfg: EEFSpheresConfig | None = None) -> EEFSpheres:
    """Builds the sphere model from its config (default: fingers, palm, wrist, camera)."""
    cfg = cfg or EEFSpheresConfig()
    centres = jnp.asarray(cfg.centres, jnp.float32).reshape(-1, 3)
    radii = jnp.asarray(cfg.radii, jnp.float32).reshape(-1)
    if centres.shape[0] != radii.shape[0] or centres.shape[0] == 0:
        raise ConfigError(
            f"collision.spheres: centres ({centres.shape[0]}) and radii ({radii.shape[0]}) must be "
            "non-empty and of equal length"
        )
    if bool(jnp.any(radii <= 0)):
        raise ConfigError("collision.spheres: every radius must be > 0")
    return EEFSpheres(centres=centres, radii=radii)


def eef_sphere_centres(T_world_eef: jaxlie.SE3 | jax.Array, spheres: EEFSpheres) -> jax.Array:
    """World positions of the spheres at EEF poses.

    Args:
      T_world_eef: `(*,)` poses (a `jaxlie.SE3` or a `(*, 7)` wxyz_xyz array).
      spheres: the sphere model.

    Returns:
      `(*, S, 3)` centres in the world frame.
    """
    if not isinstance(T_world_eef, jaxlie.SE3):
        T_world_eef = jaxlie.SE3(jnp.asarray(T_world_eef))
    T = jaxlie.SE3(T_world_eef.wxyz_xyz[..., None, :])
    return T @ spheres.centres
