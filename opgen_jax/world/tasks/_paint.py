"""Painting and physics-primitive helpers shared by the task builders (package-internal).

Paint functions receive points and normals in the part frame; the demo side of every built-in
object is its -y half. Dimensions in metres at scale 1; `s` scales the object (not the approach
and lift distances, which belong to the gripper).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from opgen_jax.world import assets as A
from opgen_jax.world.task import PhysicsPart

__all__ = ["QUAT_Z_TO_X", "QUAT_Z_TO_Y"]

def _az_deg(p: np.ndarray) -> np.ndarray:
    return np.degrees(np.arctan2(p[:, 1], p[:, 0]))


def _ang_dist(a: np.ndarray, b: float) -> np.ndarray:
    return np.abs((a - b + 180.0) % 360.0 - 180.0)


def _front(p: np.ndarray) -> np.ndarray:
    """Demo side of an object: the -y half (azimuth -90 +- 90)."""
    return p[:, 1] < 0.0

def _rgb(code: str, n: int) -> np.ndarray:
    return np.broadcast_to(A.hex_rgb(code), (n, 3)).copy()


def _rot(axis, deg) -> tuple[tuple[float, float, float], float]:
    return (tuple(float(a) for a in axis), float(np.radians(deg)))


QUAT_Z_TO_X = (float(np.cos(np.pi / 4)), 0.0, float(np.sin(np.pi / 4)), 0.0)  # +90 deg about y
QUAT_Z_TO_Y = (float(np.cos(np.pi / 4)), -float(np.sin(np.pi / 4)), 0.0, 0.0)  # -90 deg about x


def _scaled_parts(parts: list[PhysicsPart], s: float) -> tuple[PhysicsPart, ...]:
    return tuple(dataclasses.replace(p, size=tuple(s * v for v in p.size),
                                     pos=tuple(s * v for v in p.pos)) for p in parts)


def _ring_walls(r_mid: float, thickness: float, z0: float, z1: float, n: int,
                body: str) -> list[PhysicsPart]:
    """`n` boxes on a circle approximating a thin vertical cylindrical wall (MuJoCo has no tube)."""
    half_w = r_mid * np.tan(np.pi / n) * 1.05
    out = []
    for k in range(n):
        phi = 2.0 * np.pi * k / n
        out.append(PhysicsPart(
            "box", (thickness / 2, float(half_w), (z1 - z0) / 2),
            pos=(float(r_mid * np.cos(phi)), float(r_mid * np.sin(phi)), (z0 + z1) / 2),
            quat=(float(np.cos(phi / 2)), 0.0, 0.0, float(np.sin(phi / 2))), body=body))
    return out
