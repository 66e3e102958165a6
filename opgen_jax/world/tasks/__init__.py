"""The six built-in tasks of the paper (drill, mug, plane, coffee pot, bin, air fryer), one module
each, the task registry (`registry.BUILDERS`) and the import of a user's own mesh (`custom`).

Every object is built procedurally (see `world.assets`): primitives unioned into one watertight
mesh, 10-25 cm, standing on the table (min z = 0), with vertex colours that differ clearly between
the demo side (the workspace's `demo_azimuth_deg`, always the -y half here) and the far side:
logos, stripes and a light colour in front, darker plain colours at the back. The skill maths
shared by all of them (grasp pose -> bottleneck and skill) is in `skills`.
"""

from opgen_jax.world.tasks.custom import load_custom_task
from opgen_jax.world.tasks.registry import BUILDERS, TASK_NAMES, get_task
from opgen_jax.world.tasks.sheet import contact_sheet
from opgen_jax.world.tasks.skills import (
    FPS,
    TaskSpec,
    eef_quat,
    finish_task,
    grasp_pose,
    min_jerk,
    skill_from_grasp,
)

__all__ = [
    "BUILDERS",
    "FPS",
    "TASK_NAMES",
    "TaskSpec",
    "contact_sheet",
    "eef_quat",
    "finish_task",
    "get_task",
    "grasp_pose",
    "load_custom_task",
    "min_jerk",
    "skill_from_grasp",
]
