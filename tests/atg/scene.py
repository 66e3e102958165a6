"""A synthetic task for ATG tests: a box on the table, the bottleneck in front of it (-y side)."""

import jax.numpy as jnp
import numpy as np
import trimesh

from opgen_jax.geometry import look_at
from opgen_jax.world.task import Skill, Task, Workspace

CENTRE = np.array([0.0, 0.0, 0.06])
GOAL_POS = np.array([0.0, -0.17, 0.08])


def box_task() -> Task:
    mesh = trimesh.creation.box(extents=(0.08, 0.08, 0.12))
    mesh.apply_translation(CENTRE)
    goal = np.asarray(look_at(jnp.asarray(GOAL_POS), jnp.asarray(CENTRE)).wxyz_xyz, np.float64)
    return Task(
        name="box",
        kind="grasp",
        mesh=mesh,
        object_center=CENTRE,
        bottleneck=goal,
        skill=Skill(eef_poses=goal[None], gripper=np.zeros(1)),
        workspace=Workspace(),
        bottleneck_threshold=0.18,
    )
