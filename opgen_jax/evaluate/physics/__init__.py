"""Physics check (beyond the paper): replay the demo's skill in MuJoCo from where the policy stopped.

The skill is expressed relative to the bottleneck B and applied from the stopping pose E_stop, so
the mocap gripper follows `E_stop @ (B^-1 S_j)` for every skill pose S_j (20 Hz, linearly
interpolated between control steps), with the skill's gripper commands. The task's condition
(`task.success`) is then read: grasp — the object's centre of mass stays at least `lift_height`
above its start for `hold_s` seconds after the skill; place (bin) — the trash's centre lies inside
the bin's opening box; drawer — the drawer's slide joint has opened past `drawer_open`.

The replay is open loop, so one schedule (`PhysicsScene.schedule`: control-step segments, gripper
commands, phase lengths) drives all three backends: the serial reference `PhysicsScene.check` (a
Python loop over `mj_step`), the batched `check_skill` (MuJoCo's multi-threaded
`mujoco.rollout`, the same steps bit for bit) and `mjx.check_skill_mjx` (MJX, GPU).

Modules: `replay` (skill targets, schedule, outcome; numpy), `scene` (the MuJoCo model and the CPU
checks), `mjcf` (the scene's MJCF), `mjx` (the MJX check; imported on demand, it needs mujoco.mjx).
"""

from opgen_jax.evaluate.physics.replay import PhysicsOutcome, ReplaySchedule, skill_targets
from opgen_jax.evaluate.physics.scene import (
    CHECK_IMPLS,
    ROLLOUT_CHUNK_BYTES,
    PhysicsScene,
    check_skill,
    mujoco_log_file,
)

__all__ = [
    "CHECK_IMPLS",
    "ROLLOUT_CHUNK_BYTES",
    "PhysicsOutcome",
    "PhysicsScene",
    "ReplaySchedule",
    "check_skill",
    "mujoco_log_file",
    "skill_targets",
]
