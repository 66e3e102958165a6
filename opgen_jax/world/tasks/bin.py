"""The pedal trash bin: release the held paper ball over the opening (a place task)."""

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
    _scaled_parts,
)
from opgen_jax.world.tasks.skills import TaskSpec, grasp_pose

__all__ = ["build"]


def build(s: float, seed: int) -> TaskSpec:
    """Pedal trash bin, open top; the gripper holds a paper ball and releases it over the opening."""
    r0, r1, h, wall = 0.075 * s, 0.090 * s, 0.195 * s, 0.004 * s
    lip = 0.008 * s
    profile = [[0, 0], [r0, 0], [r1, h], [r1 + 0.004 * s, h], [r1 + 0.004 * s, h + lip],
               [r1 - wall, h + lip], [r0 - wall, 0.006 * s], [0, 0.006 * s]]

    def body_paint(p, n):
        az, z = _az_deg(p), p[:, 2] / s
        r = np.hypot(p[:, 0], p[:, 1]) / s
        r_wall = 0.075 + (0.090 - 0.075) * np.clip(z / 0.195, 0, 1)
        outer = r > r_wall - 0.0025
        c = _rgb("#3d3d3d", len(p))  # back: dark grey
        front = _front(p) & outer
        c[front] = A.hex_rgb("#2e8b57")  # front: green
        band = front & (np.abs(z - 0.165) < 0.008)
        c[band] = A.hex_rgb("#f0f0f0")
        da = _ang_dist(az, -90.0) * np.pi / 180.0 * 0.08  # arc length around the logo centre
        rho = np.hypot(da, z - 0.095)
        logo = front & (rho < 0.032) & (rho > 0.020)
        c[logo] = A.hex_rgb("#f0f0f0")
        c[front & (rho < 0.010)] = A.hex_rgb("#f0f0f0")
        c[~outer & (z > 0.001)] = A.hex_rgb("#111111")  # inside
        c[z > 0.1945] = A.hex_rgb("#bdbdbd")  # lip
        return c

    parts = [
        A.Part(A.grid_box([s * 0.06, s * 0.04, s * 0.014], A.transform(translation=(0, -s * 0.088, s * 0.007))),
               A.solid("#c0c0c0")),
        A.Part(A.revolve(profile, edge=0.008), body_paint),
    ]
    mesh = A.build_mesh(parts, seed=seed)
    z_top = h + lip
    release = grasp_pose(approach=(0, 0, -1), opening=(1, 0, 0), tcp=(0, 0, z_top + 0.02))
    r_mid = (r0 + r1) / 2 / s
    physics = [PhysicsPart("cylinder", (0.075, 0.003), pos=(0, 0, 0.003), body="fixed")]
    physics += _ring_walls(r_mid, 0.006, 0.0, 0.203, 16, "fixed")
    physics = list(_scaled_parts(physics, s))
    # The trash is held from the start: its pose is given in the EEF frame (at the TCP).
    physics.append(PhysicsPart("sphere", (0.025,), pos=(0.0, 0.0, 0.0), body="trash"))
    inner = 0.070 * s
    success = {"bin_min": (-inner, -inner, 0.0), "bin_max": (inner, inner, float(z_top)),
               "trash_radius": 0.025, "trash_frame": "eef"}
    return TaskSpec("bin", "place", mesh, release, 0.08, 0.06, tuple(physics), success, -90.0)
