"""A small synthetic grasp task for tests that must not depend on the built-in task designs."""

import numpy as np
import trimesh

from opgen_jax.world.task import Skill, Task, Workspace


def box_task() -> Task:
    """An 8 x 6 x 12 cm box on the table, red front (-y), blue back; a side pre-grasp on -y."""
    mesh = trimesh.creation.box(extents=(0.08, 0.06, 0.12))
    mesh.apply_translation([0.0, 0.0, 0.06])
    colours = np.where(mesh.vertices[:, 1:2] < 0, [220, 40, 40, 255], [40, 60, 220, 255]).astype(np.uint8)
    mesh.visual = trimesh.visual.ColorVisuals(mesh, vertex_colors=colours)
    center = np.array([0.0, 0.0, 0.06])
    b_pos = np.array([0.0, -0.11, 0.08])
    # EEF +z points at the box (+y world); +y (finger opening) along world x
    R = np.stack([np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])], axis=1)
    q = trimesh.transformations.quaternion_from_matrix(np.block([[R, np.zeros((3, 1))], [np.zeros((1, 3)), 1]]))
    bottleneck = np.concatenate([q, b_pos])
    n = 30
    sk = np.repeat(bottleneck[None], n, axis=0)
    sk[:10, 5] = np.linspace(-0.11, -0.05, 10)
    sk[10:, 5] = -0.05
    sk[20:, 6] = np.linspace(0.08, 0.16, 10)
    grip = np.zeros(n)
    grip[12:] = 1.0
    return Task(
        name="box", kind="grasp", mesh=mesh, object_center=center, bottleneck=bottleneck,
        skill=Skill(eef_poses=sk, gripper=grip),
        workspace=Workspace(radius=(0.32, 0.40), elevation_deg=(30.0, 50.0), demo_azimuth_deg=-90.0),
        bottleneck_threshold=0.125,
    )
