"""The coffee pot: grasp the loop handle from behind and lift."""

from __future__ import annotations

import numpy as np

from opgen_jax.world import assets as A
from opgen_jax.world.task import PhysicsPart
from opgen_jax.world.tasks._paint import (
    QUAT_Z_TO_X,
    _ang_dist,
    _az_deg,
    _front,
    _rgb,
    _rot,
    _scaled_parts,
)
from opgen_jax.world.tasks.skills import TaskSpec, grasp_pose

__all__ = ["build"]


def build(s: float, seed: int) -> TaskSpec:
    """Coffee pot: bulged body, domed lid with knob, spout at +x, loop handle at -x (grasped)."""
    profile = np.array([[0, 0], [0.055, 0], [0.060, 0.03], [0.060, 0.06], [0.052, 0.11],
                        [0.044, 0.145], [0.046, 0.150], [0.040, 0.160], [0.025, 0.168],
                        [0.010, 0.170], [0.010, 0.180], [0.0, 0.182]]) * s

    def body_paint(p, n):
        az, z = _az_deg(p), p[:, 2] / s
        c = _rgb("#1c1c1c", len(p))  # back: black enamel
        front = _front(p) & (z < 0.146)
        c[front] = A.hex_rgb("#b22222")  # front: red enamel
        label = front & (_ang_dist(az, -90.0) < 32.0) & (np.abs(z - 0.065) < 0.025)
        c[label] = A.hex_rgb("#fdf6e3")
        c[label & (np.abs(z - 0.065) < 0.004)] = A.hex_rgb("#b22222")
        bands = front & ((np.abs(z - 0.115) < 0.003) | (np.abs(z - 0.125) < 0.003))
        c[bands] = A.hex_rgb("#fdf6e3")
        c[(z >= 0.146) & (z < 0.169)] = A.hex_rgb("#b8b8b8")  # lid
        return c

    T_x = A.transform(_rot((0, 1, 0), 90))
    spout_T = A.transform(_rot((0, 1, 0), 55), (s * 0.045, 0, s * 0.07))
    parts = [
        A.Part(A.revolve(np.array([[0, 0], [0.016, 0], [0.008, 0.075], [0, 0.075]]) * s, spout_T),
               A.solid("#b22222")),
        A.Part(A.capsule(s * 0.011, s * 0.080, A.transform(translation=(s * -0.095, 0, s * 0.095))),
               A.solid("#262626")),
        A.Part(A.capsule(s * 0.009, s * 0.050, A.transform(translation=(s * -0.070, 0, s * 0.055)) @ T_x),
               A.solid("#262626")),
        A.Part(A.capsule(s * 0.009, s * 0.050, A.transform(translation=(s * -0.068, 0, s * 0.135)) @ T_x),
               A.solid("#262626")),
        A.Part(A.revolve(profile), body_paint),
    ]
    mesh = A.build_mesh(parts, seed=seed)
    grasp = grasp_pose(approach=(1, 0, 0), opening=(0, -1, 0), tcp=(-0.095 * s, 0, 0.095 * s))
    physics = _scaled_parts([
        PhysicsPart("cylinder", (0.056, 0.075), pos=(0, 0, 0.075)),
        PhysicsPart("cylinder", (0.042, 0.016), pos=(0, 0, 0.166)),
        PhysicsPart("capsule", (0.011, 0.040), pos=(-0.095, 0, 0.095)),
        PhysicsPart("capsule", (0.009, 0.025), pos=(-0.070, 0, 0.055), quat=QUAT_Z_TO_X),
        PhysicsPart("capsule", (0.009, 0.025), pos=(-0.068, 0, 0.135), quat=QUAT_Z_TO_X),
        PhysicsPart("capsule", (0.010, 0.035), pos=(0.075, 0, 0.092),
                    quat=(float(np.cos(np.radians(27.5))), 0.0, float(np.sin(np.radians(27.5))), 0.0)),
    ], s)
    return TaskSpec("coffee_pot", "grasp", mesh, grasp, 0.10, 0.10, physics,
                    {"lift_height": 0.05, "hold_s": 5.0}, -120.0)
