"""The mug: grasp the front rim top-down, fingers across the wall, and lift."""

from __future__ import annotations

import numpy as np

from opgen_jax.world import assets as A
from opgen_jax.world.task import PhysicsPart
from opgen_jax.world.tasks._paint import (
    _ang_dist,
    _az_deg,
    _front,
    _rgb,
    _ring_walls,
    _rot,
    _scaled_parts,
)
from opgen_jax.world.tasks.skills import TaskSpec, grasp_pose

__all__ = ["build"]


def build(s: float, seed: int) -> TaskSpec:
    """Mug with a torus handle at +x; grasped top-down at the front rim, fingers across the wall."""
    r_out, wall, h, bottom = 0.040 * s, 0.005 * s, 0.095 * s, 0.008 * s

    def body_paint(p, n):
        az, z, r = _az_deg(p), p[:, 2] / s, np.hypot(p[:, 0], p[:, 1])
        c = _rgb("#3b6e8f", len(p))  # back: steel blue
        outer = r > r_out - wall / 2
        front = _front(p)
        c[front & outer] = A.hex_rgb("#f4efe6")  # front: cream
        logo = front & outer & (_ang_dist(az, -90.0) < 28.0) & (np.abs(z - 0.045) < 0.022)
        c[logo] = A.hex_rgb("#c0392b")
        heart = logo & (_ang_dist(az, -90.0) < 12.0) & (np.abs(z - 0.045) < 0.009)
        c[heart] = A.hex_rgb("#f4efe6")
        stripes = front & outer & ((np.abs(z - 0.082) < 0.003) | (np.abs(z - 0.074) < 0.003))
        c[stripes] = A.hex_rgb("#1f4e9c")
        c[~outer] = A.hex_rgb("#d9d9d9")  # inside
        c[z < 0.001] = A.hex_rgb("#7a7a7a")  # foot
        return c

    body = A.revolve([[0, 0], [r_out, 0], [r_out, h], [r_out - wall, h], [r_out - wall, bottom],
                      [0, bottom]])
    cx = r_out + 0.006 * s
    ring = A.torus(0.027 * s, 0.0065 * s, A.transform(_rot((1, 0, 0), 90), (cx, 0, 0.050 * s)))
    handle = A.difference(ring, A.cylinder(r_out - wall / 2, h * 2, A.transform(translation=(0, 0, h))))
    parts = [A.Part(handle, A.solid("#2d2420")), A.Part(body, body_paint)]
    mesh = A.build_mesh(parts, seed=seed)
    r_rim = r_out - wall / 2
    grasp = grasp_pose(approach=(0, 0, -1), opening=(0, 1, 0), tcp=(0, -r_rim, h - 0.015 * s))
    physics = [PhysicsPart("cylinder", (0.040, 0.004), pos=(0, 0, 0.004))]
    physics += _ring_walls(0.0375, 0.005, 0.0, 0.095, 16, "object")
    physics += [PhysicsPart("capsule", (0.0065, 0.022), pos=(0.073, 0, 0.050))]
    return TaskSpec("mug", "grasp", mesh, grasp, 0.10, 0.10, _scaled_parts(physics, s),
                    {"lift_height": 0.05, "hold_s": 5.0}, -60.0)
