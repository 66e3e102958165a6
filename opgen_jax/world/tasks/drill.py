"""The cordless drill: grasp the vertical handle from the front and lift."""

from __future__ import annotations

import numpy as np

from opgen_jax.world import assets as A
from opgen_jax.world.task import PhysicsPart
from opgen_jax.world.tasks._paint import QUAT_Z_TO_X, _front, _rgb, _rot, _scaled_parts
from opgen_jax.world.tasks.skills import TaskSpec, grasp_pose

__all__ = ["build"]


def build(s: float, seed: int) -> TaskSpec:
    """Cordless drill: battery on the table, vertical handle, horizontal motor body along +x."""
    yellow, teal, black = "#f2b705", "#2f5d62", "#1b1b1b"

    def body_paint(p, n):
        # Front (-y): yellow, black logo panel with yellow text bars, red stripe; back: dark teal.
        x, z = p[:, 0] / s, p[:, 2] / s  # part frame = world, translated to the body axis
        c = _rgb(teal, len(p))
        front = _front(p)
        c[front] = A.hex_rgb(yellow)
        logo = front & (np.abs(x - 0.01) < 0.035) & (np.abs(z) < 0.016) & (p[:, 1] / s < -0.015)
        c[logo] = A.hex_rgb(black)
        text = logo & (np.abs(z) < 0.006) & (((x - 0.01) * 180.0 % 2.0) < 1.3)
        c[text] = A.hex_rgb(yellow)
        stripe = front & (np.abs(z + 0.022) < 0.004)
        c[stripe] = A.hex_rgb("#c0392b")
        return c

    def handle_paint(p, n):
        z = p[:, 2] / s
        c = _rgb(black, len(p))
        grip = _front(p) & (p[:, 1] / s < -0.012) & ((z * 100.0 % 1.5) < 0.6)
        c[grip] = A.hex_rgb("#8a8a8a")
        return c

    def battery_paint(p, n):
        x, z = p[:, 0] / s, p[:, 2] / s
        c = _rgb("#2b2b2b", len(p))
        led = _front(p) & (p[:, 1] / s < -0.03) & (np.abs(z - 0.03) < 0.005) & (np.abs(x) < 0.03)
        c[led] = A.hex_rgb("#e74c3c")
        back_label = (p[:, 1] / s > 0.03) & (np.abs(z - 0.022) < 0.012)
        c[back_label] = A.hex_rgb("#4a4a4a")
        return c

    z_body = 0.165
    T_body = A.transform(translation=(0, 0, s * z_body))
    T_x = A.transform(_rot((0, 1, 0), 90), (0, 0, 0))
    parts = [
        A.Part(A.grid_box([s * 0.036, s * 0.030, s * 0.115], A.transform(translation=(0, 0, s * 0.0925))),
               handle_paint),
        A.Part(A.grid_box([s * 0.014, s * 0.012, s * 0.016], A.transform(translation=(s * 0.024, 0, s * 0.125))),
               A.solid("#c0392b")),
        A.Part(A.grid_box([s * 0.095, s * 0.070, s * 0.045], A.transform(translation=(0, 0, s * 0.0225))),
               battery_paint),
        A.Part(A.capsule(s * 0.030, s * 0.12, T_body @ A.transform(translation=(s * 0.015, 0, 0)) @ T_x),
               body_paint, T_body),
        A.Part(A.revolve([[0, 0], [s * 0.020, 0], [s * 0.014, s * 0.035], [0, s * 0.035]],
                         A.transform(translation=(s * 0.09, 0, s * z_body)) @ T_x), A.solid("#3a3a3a")),
        A.Part(A.cylinder(s * 0.004, s * 0.045, A.transform(translation=(s * 0.1425, 0, s * z_body)) @ T_x),
               A.solid("#c8c8c8")),
    ]
    mesh = A.build_mesh(parts, seed=seed)
    z_grasp = 0.095 * s
    grasp = grasp_pose(approach=(0, 1, 0), opening=(1, 0, 0), tcp=(0, 0, z_grasp))
    physics = _scaled_parts([
        PhysicsPart("box", (0.018, 0.015, 0.0575), pos=(0, 0, 0.0925)),
        PhysicsPart("box", (0.0475, 0.035, 0.0225), pos=(0, 0, 0.0225)),
        PhysicsPart("capsule", (0.030, 0.060), pos=(0.015, 0, z_body), quat=QUAT_Z_TO_X),
        PhysicsPart("cylinder", (0.017, 0.0175), pos=(0.1075, 0, z_body), quat=QUAT_Z_TO_X),
    ], s)
    return TaskSpec("drill", "grasp", mesh, grasp, 0.10, 0.10, physics,
                    {"lift_height": 0.05, "hold_s": 5.0}, -90.0)
