"""The air fryer: grasp the drawer grip and pull the drawer open (a drawer task)."""

from __future__ import annotations

import numpy as np

from opgen_jax.world import assets as A
from opgen_jax.world.task import PhysicsPart
from opgen_jax.world.tasks._paint import _rgb, _scaled_parts
from opgen_jax.world.tasks.skills import TaskSpec, grasp_pose

__all__ = ["build"]


def build(s: float, seed: int) -> TaskSpec:
    """Air fryer: housing, drawer front at -y with a protruding grip, display on the top front."""
    W, D, H = 0.20, 0.20, 0.25  # x, y, z of the housing
    y_front = -0.10

    def housing_paint(p, n):
        x, y, z = p[:, 0] / s, p[:, 1] / s, p[:, 2] / s
        c = _rgb("#1a1a1a", len(p))  # back, sides: matte black
        front = y < y_front + 0.002
        c[front] = A.hex_rgb("#b9bec4")  # front: brushed silver
        vents = (y > 0.095) & (np.abs(x) < 0.07) & (z > 0.15) & (z < 0.22) & ((z * 100 % 1.2) < 0.45)
        c[vents] = A.hex_rgb("#5a5a5a")
        top = z > H - 0.001
        c[top] = A.hex_rgb("#2c2c2c")
        c[top & (y < -0.03) & (np.hypot(x, y + 0.065) < 0.025)] = A.hex_rgb("#b9bec4")  # dial
        return c

    def drawer_paint(p, n):
        y, z = p[:, 1] / s, p[:, 2] / s
        c = _rgb("#202020", len(p))
        trim = (np.abs(z - 0.123) < 0.003) | (np.abs(z - 0.027) < 0.003)
        c[trim & (y < y_front - 0.005)] = A.hex_rgb("#d4d4d4")
        return c

    def display_paint(p, n):
        x, z = p[:, 0] / s, p[:, 2] / s
        c = _rgb("#0b1d3a", len(p))
        digits = (np.abs(z - 0.20) < 0.008) & (np.abs(x) < 0.025) & ((x * 100 % 1.2) < 0.7)
        c[digits] = A.hex_rgb("#40e0ff")
        return c

    parts = [
        A.Part(A.grid_box([s * 0.032, s * 0.040, s * 0.060], A.transform(translation=(0, s * -0.128, s * 0.08))),
               A.solid("#111111")),
        A.Part(A.grid_box([s * 0.10, s * 0.006, s * 0.045], A.transform(translation=(0, s * (y_front - 0.0015), s * 0.20))),
               display_paint),
        A.Part(A.grid_box([s * 0.17, s * 0.014, s * 0.11], A.transform(translation=(0, s * (y_front - 0.005), s * 0.075))),
               drawer_paint),
        A.Part(A.grid_box([s * W, s * D, s * H], A.transform(translation=(0, s * (y_front + D / 2), s * H / 2)),
                          edge=0.008), housing_paint),
    ]
    mesh = A.build_mesh(parts, seed=seed, max_faces=20000)
    grasp = grasp_pose(approach=(0, 1, 0), opening=(1, 0, 0), tcp=(0, -0.136 * s, 0.08 * s))
    yb = y_front + D  # back face
    physics = _scaled_parts([
        PhysicsPart("box", (W / 2, D / 2, 0.06), pos=(0, y_front + D / 2, 0.19), body="fixed"),
        PhysicsPart("box", (W / 2, (yb - 0.0) / 2, 0.065), pos=(0, yb / 2, 0.065), body="fixed"),
        PhysicsPart("box", (W / 2, 0.05, 0.01), pos=(0, -0.05, 0.01), body="fixed"),
        PhysicsPart("box", (0.0075, 0.05, 0.055), pos=(-0.0925, -0.05, 0.075), body="fixed"),
        PhysicsPart("box", (0.0075, 0.05, 0.055), pos=(0.0925, -0.05, 0.075), body="fixed"),
        PhysicsPart("box", (0.085, 0.056, 0.055), pos=(0, -0.056, 0.075), body="drawer"),
        PhysicsPart("box", (0.016, 0.020, 0.030), pos=(0, -0.128, 0.08), body="drawer"),
    ], s)
    success = {"drawer_open": 0.06, "drawer_axis": (0.0, -1.0, 0.0), "drawer_range": 0.12}
    return TaskSpec("fryer", "drawer", mesh, grasp, 0.10, 0.10, physics, success, -90.0)
