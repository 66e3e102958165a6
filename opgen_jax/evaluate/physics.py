"""Physics check (beyond the paper): replay the demo's skill in MuJoCo from where the policy stopped.

The skill is expressed relative to the bottleneck B and applied from the stopping pose E_stop, so
the mocap gripper follows `E_stop @ (B^-1 S_j)` for every skill pose S_j (20 Hz, linearly
interpolated between control steps), with the skill's gripper commands. The task's condition
(`task.success`) is then read: grasp — the object's centre of mass stays at least `lift_height`
above its start for `hold_s` seconds after the skill; place (bin) — the trash's centre lies inside
the bin's opening box; drawer — the drawer's slide joint has opened past `drawer_open`.
"""

from __future__ import annotations

import dataclasses
import time

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from opgen_jax.errors import ConfigError
from opgen_jax.evaluate._mjcf import CLOSE_TARGET, FINGER_TRAVEL, build_mjcf
from opgen_jax.evaluate.config import PhysicsConfig
from opgen_jax.world.task import Task

__all__ = ["PhysicsOutcome", "PhysicsScene", "check_skill", "skill_targets"]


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


def _se3(q_wxyz: np.ndarray, p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(np.asarray(q_wxyz, np.float64), scalar_first=True).as_matrix()
    T[:3, 3] = p
    return T


def _pose7(T: np.ndarray) -> np.ndarray:
    q = Rotation.from_matrix(T[:3, :3]).as_quat(scalar_first=True)
    return np.concatenate([q, T[:3, 3]])


def skill_targets(task: Task, stop_pose: np.ndarray) -> np.ndarray:
    """The skill replayed from the stop pose: `E_stop @ (B^-1 S_j)` for every skill pose, `(S, 7)`."""
    E = _se3(stop_pose[:4], stop_pose[4:7])
    B_inv = np.linalg.inv(_se3(task.bottleneck[:4], task.bottleneck[4:7]))
    S = np.asarray(task.skill.eef_poses, np.float64)
    return np.stack([_pose7(E @ B_inv @ _se3(s[:4], s[4:7])) for s in S])


class PhysicsScene:
    """A task's MuJoCo model, compiled once; `check` replays the skill from one stop pose (CPU).

    Args:
      task: the task (needs `physics_parts` and `success`).
      cfg: physics settings.
      fps: control rate of the skill's poses, Hz.
    """

    def __init__(self, task: Task, cfg: PhysicsConfig | None = None, fps: float = 20.0):
        self.task = task
        self.cfg = cfg or PhysicsConfig()
        self.fps = float(fps)
        if not task.physics_parts:
            raise ConfigError(f"task {task.name!r} has no physics_parts; set eval.physics.enabled=false to skip the check")
        if task.kind not in ("grasp", "place", "drawer"):
            raise ConfigError(f"task {task.name!r}: kind {task.kind!r} has no physical condition")
        self.xml = build_mjcf(task, timestep=self.cfg.timestep, friction=self.cfg.friction,
                              grip_force=self.cfg.grip_force, object_density=self.cfg.object_density,
                              trash_density=self.cfg.trash_density)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._hand_q = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "hand_free")]
        self._fingers = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in ("finger_pos", "finger_neg")]
        self._mocap = m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "hand_target")]
        self._body = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in ("object", "drawer", "trash")}
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "trash_free")
        self._trash_q = m.jnt_qposadr[jid] if jid >= 0 else None
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "drawer_slide")
        self._drawer_q = m.jnt_qposadr[jid] if jid >= 0 else None
        self._substeps = max(1, int(round(1.0 / (self.fps * self.cfg.timestep))))
        s = task.success
        if task.kind == "grasp" and self._body["object"] < 0:
            raise ConfigError(f"task {task.name!r} (grasp) needs physics parts on body 'object'")
        if task.kind == "drawer" and self._drawer_q is None:
            raise ConfigError(f"task {task.name!r} (drawer) needs physics parts on body 'drawer'")
        if task.kind == "place" and (self._trash_q is None or "bin_min" not in s or "bin_max" not in s):
            raise ConfigError(f"task {task.name!r} (place) needs 'trash' parts and success bin_min/bin_max")

    def _set_gripper(self, closed: float) -> None:
        self.data.ctrl[:] = CLOSE_TARGET if closed > 0.5 else 0.0

    def _drive(self, p0: np.ndarray, p1: np.ndarray, closed: float, record=None) -> None:
        """One control step: the mocap moves linearly (nlerp rotation) from pose p0 to p1."""
        d = self.data
        self._set_gripper(closed)
        q0, q1 = p0[:4], p1[:4] if np.dot(p0[:4], p1[:4]) >= 0 else -p1[:4]
        for k in range(1, self._substeps + 1):
            s = k / self._substeps
            q = (1 - s) * q0 + s * q1
            d.mocap_quat[self._mocap] = q / np.linalg.norm(q)
            d.mocap_pos[self._mocap] = (1 - s) * p0[4:7] + s * p1[4:7]
            mujoco.mj_step(self.model, d)
            if record is not None:
                record.append(self._measure())

    def _measure(self) -> float:
        d = self.data
        if self.task.kind == "grasp":
            return float(d.xipos[self._body["object"], 2])
        if self.task.kind == "drawer":
            return float(d.qpos[self._drawer_q])
        return 0.0

    def reset(self, stop_pose: np.ndarray) -> None:
        """Puts the hand (and a held trash) at the stop pose, fingers as at the skill's start."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        pose = np.asarray(stop_pose, np.float64)
        pose = np.concatenate([pose[:4] / np.linalg.norm(pose[:4]), pose[4:7]])
        d.qpos[self._hand_q : self._hand_q + 3] = pose[4:7]
        d.qpos[self._hand_q + 3 : self._hand_q + 7] = pose[:4]
        d.mocap_pos[self._mocap] = pose[4:7]
        d.mocap_quat[self._mocap] = pose[:4]
        closed0 = float(self.task.skill.gripper[0])
        if self._trash_q is not None:
            part = next(p for p in self.task.physics_parts if p.body == "trash")
            T = _se3(pose[:4], pose[4:7]) @ _se3(part.quat, part.pos)  # trash given in the EEF frame
            t7 = _pose7(T)
            d.qpos[self._trash_q : self._trash_q + 3] = t7[4:7]
            d.qpos[self._trash_q + 3 : self._trash_q + 7] = t7[:4]
            if closed0 > 0.5:  # pads on the ball's surface: it is held from the start
                width = 2.0 * float(part.size[0]) if part.kind == "sphere" else 0.0
                q = float(np.clip(FINGER_TRAVEL - width / 2.0, 0.0, FINGER_TRAVEL))
                for a in self._fingers:
                    d.qpos[a] = q
        self._set_gripper(closed0)
        mujoco.mj_forward(m, d)

    def check(self, stop_pose: np.ndarray) -> PhysicsOutcome:
        """Replays the skill from `(7,)` wxyz_xyz `stop_pose` and tests the task's condition."""
        task, cfg, s = self.task, self.cfg, self.task.success
        targets = skill_targets(task, stop_pose)
        grip = np.asarray(task.skill.gripper, np.float64)
        self.reset(targets[0])
        settle_steps = max(1, int(round(0.2 * self.fps)))  # let the object rest on the table
        for _ in range(settle_steps):
            self._drive(targets[0], targets[0], grip[0])
        base = self._measure()
        for j in range(len(targets) - 1):
            self._drive(targets[j], targets[j + 1], grip[j])
        last, g_last = targets[-1], grip[-1]
        if task.kind == "grasp":
            lift = float(s.get("lift_height", 0.05))
            hold = float(cfg.hold_s if cfg.hold_s is not None else s.get("hold_s", 5.0))
            rec: list[float] = []
            for _ in range(max(1, int(round(hold * self.fps)))):
                self._drive(last, last, g_last, record=rec)
            value = float(np.min(rec) - base)
            return PhysicsOutcome(value >= lift, value, f"lift >= {lift:g} m for {hold:g} s")
        for _ in range(max(1, int(round(cfg.settle_s * self.fps)))):
            self._drive(last, last, g_last)
        if task.kind == "drawer":
            need = float(s.get("drawer_open", 0.05))
            value = float(self._measure())
            return PhysicsOutcome(value >= need, value, f"drawer opened >= {need:g} m")
        lo, hi = np.asarray(s["bin_min"], np.float64), np.asarray(s["bin_max"], np.float64)
        p = np.asarray(self.data.xpos[self._body["trash"]], np.float64)
        outside = float(np.linalg.norm(np.maximum(lo - p, 0.0) + np.maximum(p - hi, 0.0)))
        return PhysicsOutcome(outside == 0.0, outside, "trash centre inside the bin box")


def check_skill(
    task: Task,
    stop_poses: np.ndarray,
    cfg: PhysicsConfig | None = None,
    *,
    fps: float = 20.0,
    scene: PhysicsScene | None = None,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Physics check of many stop poses on the CPU (one compiled model, reset per pose).

    Args:
      task: the task.
      stop_poses: `(M, 7)` wxyz_xyz EEF poses where the policies commanded close.
      cfg: physics settings.
      fps: skill control rate.
      scene: a prebuilt `PhysicsScene` to reuse.

    Returns:
      success `(M,)` bool, measured values `(M,)` float (see `PhysicsOutcome.value`), and the
      seconds it took.
    """
    t0 = time.perf_counter()
    poses = np.asarray(stop_poses, np.float64).reshape(-1, 7)
    scene = scene or PhysicsScene(task, cfg, fps)
    outs = [scene.check(p) for p in poses]
    ok = np.array([o.success for o in outs], bool)
    vals = np.array([o.value for o in outs], np.float64)
    return ok, vals, time.perf_counter() - t0
