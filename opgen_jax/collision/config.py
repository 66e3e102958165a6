"""Typed configs of the collision module: SDF baking and the EEF collision spheres."""

from __future__ import annotations

import dataclasses

__all__ = ["SDFConfig", "EEFSpheresConfig", "default_sphere_centres", "default_sphere_radii"]

# Wrist-camera position in the EEF frame; equals `opgen_jax.world.task.default_T_eef_cam()`'s
# translation with its default arguments (tests/collision check they agree).
CAMERA_POSITION = (0.0, -0.045, -0.10)


@dataclasses.dataclass
class SDFConfig:
    """How the signed-distance grid is baked.

    Attributes:
      voxel_size: grid spacing, m (paper scale 5 mm; smoke: 1 cm).
      padding: margin around the mesh's bounding box, m; beyond it the lookup extrapolates.
      sign: "winding" (robust to holes) or "normal".
    """

    voxel_size: float = 0.005
    padding: float = 0.05
    sign: str = "winding"


def default_sphere_centres() -> tuple[tuple[float, float, float], ...]:
    """Sphere centres in the EEF frame (TCP origin, +z approach, +y finger opening), m.

    Two fingers (jaw open 8 cm: pads at y = +-4 cm, 5 cm long, tips at the TCP), the palm across
    the finger bases, the wrist flange behind it and the wrist camera.
    """
    fingers = tuple((0.0, s * 0.04, z) for s in (-1.0, 1.0) for z in (-0.005, -0.025, -0.045))
    palm = tuple((0.0, y, -0.075) for y in (-0.03, 0.0, 0.03))
    wrist = ((0.0, 0.0, -0.125),)
    camera = (CAMERA_POSITION,)
    return fingers + palm + wrist + camera


def default_sphere_radii() -> tuple[float, ...]:
    """Radii matching `default_sphere_centres`, m."""
    return (0.012,) * 6 + (0.03,) * 3 + (0.04,) + (0.025,)


@dataclasses.dataclass
class EEFSpheresConfig:
    """The end-effector as a set of spheres in the EEF frame.

    Attributes:
      centres: `S` sphere centres `(x, y, z)` in the EEF frame, m.
      radii: `S` radii, m.
    """

    centres: tuple[tuple[float, float, float], ...] = dataclasses.field(default_factory=default_sphere_centres)
    radii: tuple[float, ...] = dataclasses.field(default_factory=default_sphere_radii)
