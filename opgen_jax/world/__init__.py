"""Tasks, assets, the ground-truth renderer, the scripted demonstrator and the MuJoCo scene."""

from opgen_jax.world.task import TASK_KINDS, PhysicsPart, Skill, Task, Workspace, default_T_eef_cam

__all__ = ["TASK_KINDS", "PhysicsPart", "Skill", "Task", "Workspace", "default_T_eef_cam"]
