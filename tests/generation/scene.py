"""A small procedural, asymmetric test object (a striped "mug" with a handle) and its task."""

from __future__ import annotations

import functools

import jax
import numpy as np
import trimesh

from opgen_jax.geometry import look_at
from opgen_jax.world.task import Skill, Task, Workspace

CENTER = np.array([0.0, 0.0, 0.045])


def _coloured(mesh: trimesh.Trimesh, paint) -> trimesh.Trimesh:
    v = np.asarray(mesh.vertices)
    rgb = np.clip(paint(v), 0, 1)
    mesh.visual = trimesh.visual.ColorVisuals(mesh, vertex_colors=np.concatenate(
        [np.round(rgb * 255), np.full((len(v), 1), 255)], 1).astype(np.uint8))
    return mesh


def mug_mesh() -> trimesh.Trimesh:
    """Cylinder body (r 4 cm, h 9 cm) with azimuthal colour bands and a red box handle on +x."""
    body = trimesh.creation.cylinder(radius=0.04, height=0.09, sections=48)
    body.apply_translation(CENTER)
    body = body.subdivide_to_size(0.006)

    def paint_body(p):
        a = np.arctan2(p[:, 1], p[:, 0])
        return np.stack([0.5 + 0.4 * np.cos(a), 0.5 + 0.4 * np.sin(a), 0.3 + 0.5 * (p[:, 2] / 0.09)], 1)

    handle = trimesh.creation.box(extents=(0.03, 0.015, 0.05))
    handle.apply_translation([0.05, 0.0, 0.045])
    handle = handle.subdivide_to_size(0.006)
    return trimesh.util.concatenate([_coloured(body, paint_body),
                                     _coloured(handle, lambda p: np.tile([0.85, 0.1, 0.1], (len(p), 1)))])


def box_mesh(extents=(0.08, 0.06, 0.1)) -> trimesh.Trimesh:
    """A grey box standing on the table, centred on the z axis."""
    box = trimesh.creation.box(extents=extents)
    box.apply_translation([0.0, 0.0, extents[2] / 2])
    return box


@functools.cache
def mug_task() -> Task:
    """A grasp task on `mug_mesh`, demonstrated from azimuth -90° (the -y side)."""
    mesh = mug_mesh()
    eye = CENTER + np.array([0.0, -0.09, 0.02])
    bottleneck = np.asarray(look_at(eye, CENTER).wxyz_xyz, np.float64)
    lifted = bottleneck.copy()
    lifted[6] += 0.05
    return Task(
        name="test_mug", kind="grasp", mesh=mesh, object_center=CENTER.copy(), bottleneck=bottleneck,
        skill=Skill(eef_poses=np.stack([bottleneck, lifted]), gripper=np.array([1.0, 1.0], np.float32)),
        workspace=Workspace(radius=(0.30, 0.34), elevation_deg=(30.0, 40.0), demo_azimuth_deg=-90.0),
        bottleneck_threshold=0.1,
    )


@functools.cache
def mug_demo(image_size: int = 48, motion_seconds: float = 2.0):
    from opgen_jax.world.demonstrator import DemoConfig, record_demo

    cfg = DemoConfig(image_size=image_size, motion_seconds=motion_seconds, fps=10.0)
    return record_demo(jax.random.key(0), mug_task(), cfg, device="cpu")
