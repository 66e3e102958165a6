"""The toy airplane: grasp the rear fuselage top-down and lift."""

from __future__ import annotations

import numpy as np

from opgen_jax.world import assets as A
from opgen_jax.world.task import PhysicsPart
from opgen_jax.world.tasks._paint import QUAT_Z_TO_X, QUAT_Z_TO_Y, _front, _rgb, _rot, _scaled_parts
from opgen_jax.world.tasks.skills import TaskSpec, grasp_pose

__all__ = ["build"]


def build(s: float, seed: int) -> TaskSpec:
    """Toy airplane on its landing gear, nose +x; grasped top-down at the rear fuselage."""
    zf, rf = 0.040, 0.018

    def fuselage_paint(p, n):
        x, z = p[:, 0] / s, p[:, 2] / s  # frame at the fuselage axis
        c = _rgb("#5d6d7e", len(p))  # back (+y): slate grey
        front = _front(p)
        c[front] = A.hex_rgb("#f7f7f7")
        c[front & (np.abs(z) < 0.004)] = A.hex_rgb("#d62828")  # cheat line
        win = front & (np.abs(z - 0.009) < 0.0035) & (x > -0.06) & (x < 0.07) & ((x * 100 % 1.6) < 0.8)
        c[win] = A.hex_rgb("#1d3557")
        c[x > 0.105] = A.hex_rgb("#f4a261")  # nose cone
        return c

    def wing_paint(p, n):
        x, y = p[:, 0] / s, p[:, 1] / s
        c = _rgb("#f4a261", len(p))  # +y wing: orange
        c[y < 0] = A.hex_rgb("#1d7bd1")  # -y wing: blue
        c[(y < -0.05) & (np.abs(x - 0.02) < 0.014) & (n[:, 2] > 0.5)] = A.hex_rgb("#ffffff")  # roundel
        return c

    def tail_paint(p, n):
        c = _rgb("#5d6d7e", len(p))
        c[p[:, 1] < 0.0] = A.hex_rgb("#d62828")
        return c

    T_f = A.transform(translation=(0, 0, s * zf))
    T_x = A.transform(_rot((0, 1, 0), 90))
    T_y = A.transform(_rot((1, 0, 0), 90))
    parts = [
        A.Part(A.grid_box([s * 0.060, s * 0.22, s * 0.008], A.transform(translation=(s * 0.02, 0, s * 0.034))),
               wing_paint),
        A.Part(A.grid_box([s * 0.028, s * 0.09, s * 0.006], A.transform(translation=(s * -0.092, 0, s * 0.046))),
               tail_paint),
        A.Part(A.grid_box([s * 0.028, s * 0.006, s * 0.040], A.transform(translation=(s * -0.094, 0, s * 0.062))),
               tail_paint),
        A.Part(A.grid_box([s * 0.006, s * 0.070, s * 0.010], A.transform(translation=(s * 0.123, 0, s * zf))),
               A.solid("#2b2b2b")),
        A.Part(A.capsule(s * rf, s * 0.19, T_f @ T_x), fuselage_paint, T_f),
    ]
    for y in (-0.04, 0.04):
        parts.append(A.Part(A.cylinder(s * 0.011, s * 0.008, A.transform(translation=(s * 0.02, s * y, s * 0.011)) @ T_y),
                            A.solid("#1b1b1b")))
        parts.append(A.Part(A.grid_box([s * 0.006, s * 0.004, s * 0.024], A.transform(translation=(s * 0.02, s * y, s * 0.021))),
                            A.solid("#9a9a9a")))
    parts.append(A.Part(A.grid_box([s * 0.006, s * 0.006, s * 0.026], A.transform(translation=(s * -0.085, 0, s * 0.013))),
                        A.solid("#9a9a9a")))
    mesh = A.build_mesh(parts, seed=seed)
    grasp = grasp_pose(approach=(0, 0, -1), opening=(0, 1, 0), tcp=(-0.045 * s, 0, zf * s))
    physics = _scaled_parts([
        PhysicsPart("capsule", (rf, 0.095), pos=(0, 0, zf), quat=QUAT_Z_TO_X),
        PhysicsPart("box", (0.030, 0.11, 0.004), pos=(0.02, 0, 0.034)),
        PhysicsPart("box", (0.014, 0.045, 0.003), pos=(-0.092, 0, 0.046)),
        PhysicsPart("box", (0.014, 0.003, 0.020), pos=(-0.094, 0, 0.062)),
        PhysicsPart("cylinder", (0.011, 0.004), pos=(0.02, -0.04, 0.011), quat=QUAT_Z_TO_Y),
        PhysicsPart("cylinder", (0.011, 0.004), pos=(0.02, 0.04, 0.011), quat=QUAT_Z_TO_Y),
        PhysicsPart("box", (0.003, 0.003, 0.013), pos=(-0.085, 0, 0.013)),
    ], s)
    return TaskSpec("plane", "grasp", mesh, grasp, 0.10, 0.10, physics,
                    {"lift_height": 0.05, "hold_s": 5.0}, -90.0)
