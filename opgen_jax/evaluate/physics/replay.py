"""The open-loop skill replay shared by every physics backend: skill targets from a stop pose, the
per-control-step schedule and the outcome record (no MuJoCo here: pure numpy)."""

from __future__ import annotations

import dataclasses

import numpy as np

from opgen_jax.geometry.host import matrix_to_pose, pose_to_matrix
from opgen_jax.world.task import Task

__all__ = ["PhysicsOutcome", "ReplaySchedule", "skill_targets"]


@dataclasses.dataclass(frozen=True)
class PhysicsOutcome:
    """Result of one physics check.

    Attributes:
      success: the task's physical condition holds.
      value: the measured quantity: the smallest lift over the hold window (m, grasp), the drawer
        opening (m, drawer), or the trash's distance outside the bin box (m, 0 inside; place).
      condition: human-readable condition, e.g. "lift >= 0.05 m for 5 s".
    """

    success: bool
    value: float
    condition: str


def skill_targets(task: Task, stop_pose: np.ndarray) -> np.ndarray:
    """The skill replayed from the stop pose: `E_stop @ (B^-1 S_j)` for every skill pose.

    Args:
      task: the task (bottleneck B, skill poses S_j).
      stop_pose: `(..., 7)` wxyz_xyz stop poses.

    Returns:
      `(..., S, 7)` wxyz_xyz (batched, the same values bit for bit as one pose at a time).
    """
    stop_pose = np.asarray(stop_pose, np.float64)
    E = pose_to_matrix(stop_pose[..., :7])
    B_inv = np.linalg.inv(pose_to_matrix(task.bottleneck[:7]))
    S = np.asarray(task.skill.eef_poses, np.float64)
    return matrix_to_pose((E @ B_inv)[..., None, :, :] @ pose_to_matrix(S[:, :7]))


def _unit(q: np.ndarray) -> np.ndarray:
    # np.vecdot reduces with the same dot kernel as np.linalg.norm of one vector (`_drive`), so the
    # batched quaternions equal the serial ones bit for bit (np.sum / einsum orders differ).
    return q / np.sqrt(np.vecdot(q, q))[..., None]


@dataclasses.dataclass(frozen=True)
class ReplaySchedule:
    """The open-loop replay of M stop poses, per control step (C = n_settle + S - 1 + n_end of them).

    Attributes:
      targets: `(M, S, 7)` wxyz_xyz skill poses replayed from each stop pose (`skill_targets`).
      p0, p1: `(M, C, 7)` each control step's segment: the mocap moves from p0 to p1 over
        `substeps` MuJoCo steps (p1's quaternion on p0's hemisphere, so the nlerp turns the short way).
      grip: `(C,)` the skill's gripper command of each control step (> 0.5: closed).
      ctrl: `(C, nu)` the finger actuators' targets of each control step.
      n_settle: control steps at the first pose before the skill (the object comes to rest); the
        grasp's lift is measured from the end of this phase.
      n_end: control steps at the last pose after the skill: the hold window (grasp) or the time
        before the condition is read (place, drawer).
      substeps: MuJoCo steps per control step.
    """

    targets: np.ndarray
    p0: np.ndarray
    p1: np.ndarray
    grip: np.ndarray
    ctrl: np.ndarray
    n_settle: int
    n_end: int
    substeps: int

    @property
    def n_control(self) -> int:
        """Control steps C."""
        return len(self.grip)

    def mocap(self) -> tuple[np.ndarray, np.ndarray]:
        """The mocap targets of every MuJoCo step, as `PhysicsScene._drive` sets them.

        Returns:
          positions `(M, C * substeps, 3)` and unit wxyz quaternions `(M, C * substeps, 4)`.
        """
        M, C, K = len(self.p0), self.n_control, self.substeps
        s = (np.arange(1, K + 1) / K)[:, None]  # k / substeps, k = 1..K
        a, b = self.p0[:, :, None], self.p1[:, :, None]  # (M, C, 1, 7)
        q = _unit((1 - s) * a[..., :4] + s * b[..., :4])
        pos = (1 - s) * a[..., 4:7] + s * b[..., 4:7]
        return pos.reshape(M, C * K, 3), q.reshape(M, C * K, 4)
