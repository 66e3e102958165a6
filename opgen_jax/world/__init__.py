"""Tasks, assets, the ground-truth renderer, the scripted demonstrator and the MuJoCo scene."""

from opgen_jax.world.task import TASK_KINDS, PhysicsPart, Skill, Task, Workspace, default_T_eef_cam
from opgen_jax.world.tasks import TASK_NAMES, get_task, load_custom_task

__all__ = [
    "TASK_KINDS",
    "TASK_NAMES",
    "PhysicsPart",
    "Skill",
    "Task",
    "Workspace",
    "default_T_eef_cam",
    "get_task",
    "load_custom_task",
]
