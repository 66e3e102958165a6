"""The MuJoCo scene of a task and the CPU physics check: the serial reference replay
(`PhysicsScene.check`) and the batched one through `mujoco.rollout` (`check_batch`, `check_skill`)."""

from __future__ import annotations

import contextlib
import dataclasses
import os
import time
from collections.abc import Iterator
from pathlib import Path

import mujoco
import mujoco.rollout
import numpy as np

from opgen_jax.errors import ConfigError
from opgen_jax.evaluate.config import PhysicsConfig
from opgen_jax.evaluate.physics.mjcf import CLOSE_TARGET, FINGER_TRAVEL, build_mjcf
from opgen_jax.evaluate.physics.replay import PhysicsOutcome, ReplaySchedule, skill_targets
from opgen_jax.geometry.host import matrix_to_pose, pose_to_matrix
from opgen_jax.world.task import Task

__all__ = ["CHECK_IMPLS", "ROLLOUT_CHUNK_BYTES", "PhysicsScene", "check_skill", "mujoco_log_file"]

CHECK_IMPLS = ("rollout", "serial")

# Bytes of one batched rollout call's inputs and outputs (controls and sensor values of a chunk of
# poses); the mug's default replay takes ~0.4 MB a pose, so ~80 poses a call.
ROLLOUT_CHUNK_BYTES = 32 << 20
_CONTROL_SPEC = int(mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_MOCAP_POS | mujoco.mjtState.mjSTATE_MOCAP_QUAT)
_FULL = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)


@contextlib.contextmanager
def mujoco_log_file(path: str | os.PathLike) -> Iterator[Path]:
    """MuJoCo's warnings (e.g. "Insufficient arena memory") go to the file `path` while inside,
    instead of its default MUJOCO_LOG.TXT in the working directory; the setting before is put back
    on leaving. MuJoCo's log configuration is one global (`mujoco.MjLogConfig`), so this holds for
    every thread, `mujoco.rollout`'s too. Console logging is left as it is."""
    path = Path(path)
    before = mujoco.MjLogConfig.get()
    previous = before.logfile
    before.logfile = str(path)
    before.set()
    try:
        yield path
    finally:
        now = mujoco.MjLogConfig.get()
        now.logfile = previous
        now.set()


class PhysicsScene:
    """A task's MuJoCo model, compiled once; `check` replays the skill from one stop pose (the
    serial reference), `check_batch` replays many at once through `mujoco.rollout` (CPU threads).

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
        self._rollout_model: mujoco.MjModel | None = None
        s = task.success
        if task.kind == "grasp" and self._body["object"] < 0:
            raise ConfigError(f"task {task.name!r} (grasp) needs physics parts on body 'object'")
        if task.kind == "drawer" and self._drawer_q is None:
            raise ConfigError(f"task {task.name!r} (drawer) needs physics parts on body 'drawer'")
        if task.kind == "place" and (self._trash_q is None or "bin_min" not in s or "bin_max" not in s):
            raise ConfigError(f"task {task.name!r} (place) needs 'trash' parts and success bin_min/bin_max")
        if task.kind == "grasp":
            self._need = float(s.get("lift_height", 0.05))
            self._end_s = float(self.cfg.hold_s if self.cfg.hold_s is not None else s.get("hold_s", 5.0))
            self.condition = f"lift >= {self._need:g} m for {self._end_s:g} s"
        else:
            self._end_s = float(self.cfg.settle_s)
            if task.kind == "drawer":
                self._need = float(s.get("drawer_open", 0.05))
                self.condition = f"drawer opened >= {self._need:g} m"
            else:
                self._need = 0.0
                self.condition = "trash centre inside the bin box"

    # -- the replay, shared by every backend ---------------------------------------------------

    def phases(self) -> tuple[int, int]:
        """Control steps `(n_settle, n_end)` before and after the skill (see `ReplaySchedule`)."""
        n_settle = max(1, int(round(0.2 * self.fps)))  # 0.2 s: let the object rest on the table
        return n_settle, max(1, int(round(self._end_s * self.fps)))

    def schedule(self, stop_poses: np.ndarray) -> ReplaySchedule:
        """The replay of `(M, 7)` wxyz_xyz stop poses: settle at the first skill pose, the skill's
        segments with its gripper commands, then hold (grasp) or settle (place, drawer) at the last."""
        poses = np.asarray(stop_poses, np.float64).reshape(-1, 7)
        grip = np.asarray(self.task.skill.gripper, np.float64)
        n_settle, n_end = self.phases()
        S = len(grip)
        i0 = np.concatenate([np.zeros(n_settle, int), np.arange(S - 1), np.full(n_end, S - 1)])
        i1 = np.concatenate([np.zeros(n_settle, int), np.arange(1, S), np.full(n_end, S - 1)])
        g = np.concatenate([np.full(n_settle, grip[0]), grip[:-1], np.full(n_end, grip[-1])])
        targets = skill_targets(self.task, poses)
        p0, p1 = targets[:, i0], targets[:, i1]
        flip = ~(np.vecdot(p0[..., :4], p1[..., :4]) >= 0)  # `_drive`'s test, bit for bit
        p1[..., :4][flip] *= -1.0
        ctrl = np.where(g > 0.5, CLOSE_TARGET, 0.0)[:, None] * np.ones((1, self.model.nu))
        return ReplaySchedule(targets, p0, p1, g, ctrl, n_settle, n_end, self._substeps)

    def judge(self, value: np.ndarray) -> np.ndarray:
        """The task's condition on measured values (`PhysicsOutcome.value`), any shape, bool."""
        v = np.asarray(value, np.float64)
        return v == 0.0 if self.task.kind == "place" else v >= self._need

    def bin_distance(self, p: np.ndarray) -> np.ndarray:
        """Distance of `(..., 3)` points outside the bin's box (0 inside), `(...)`."""
        s = self.task.success
        lo, hi = np.asarray(s["bin_min"], np.float64), np.asarray(s["bin_max"], np.float64)
        d = np.maximum(lo - p, 0.0) + np.maximum(p - hi, 0.0)
        return np.sqrt(np.vecdot(d, d))  # = np.linalg.norm of each row, bit for bit

    # -- serial reference ---------------------------------------------------------------------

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
            T = pose_to_matrix(pose) @ pose_to_matrix(np.concatenate([part.quat, part.pos]))  # trash in the EEF frame
            t7 = matrix_to_pose(T)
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
        """Replays the skill from `(7,)` wxyz_xyz `stop_pose` and tests the task's condition.

        One `mj_step` per Python iteration: the reference that `check_batch` reproduces.
        """
        sch = self.schedule(np.asarray(stop_pose, np.float64)[None])
        p0, p1 = sch.p0[0], sch.p1[0]
        kind = self.task.kind
        hold0 = sch.n_control - sch.n_end
        self.reset(sch.targets[0, 0])
        rec: list[float] = []
        base = 0.0
        for c in range(sch.n_control):
            self._drive(p0[c], p1[c], sch.grip[c], record=rec if kind == "grasp" and c >= hold0 else None)
            if c == sch.n_settle - 1:
                base = self._measure()
        if kind == "grasp":
            value = float(np.min(rec) - base)
        elif kind == "drawer":
            value = float(self._measure())
        else:
            value = float(self.bin_distance(np.asarray(self.data.xpos[self._body["trash"]], np.float64)))
        return PhysicsOutcome(bool(self.judge(value)), value, self.condition)

    # -- batched: mujoco.rollout ----------------------------------------------------------------

    def rollout_model(self) -> mujoco.MjModel:
        """The scene's model plus the sensors that `check_batch` reads (compiled once).

        A clock sensor, and the measured quantity: the object's centre of mass (grasp: `xipos`), the
        trash body's origin (place: `xpos`) or the drawer joint (drawer). Sensors are evaluated
        inside `mj_step`'s `mj_forward`, from the same kinematics that `check` reads from the data
        after the step, so they give the serial values exactly, at 2-4 doubles a step; the
        alternative, rollout's full state output (~30 doubles a step for the mug, then `xipos` redone
        from qpos), is 10x the memory and not bit-exact. Sensors leave the dynamics untouched.
        """
        if self._rollout_model is None:
            spec = mujoco.MjSpec.from_string(self.xml)
            clock = spec.add_sensor()
            clock.name, clock.type = "replay_clock", mujoco.mjtSensor.mjSENS_CLOCK
            meas = spec.add_sensor()
            meas.name = "replay_measure"
            if self.task.kind == "grasp":
                meas.type, meas.objtype, meas.objname = mujoco.mjtSensor.mjSENS_FRAMEPOS, mujoco.mjtObj.mjOBJ_BODY, "object"
            elif self.task.kind == "place":
                meas.type, meas.objtype, meas.objname = mujoco.mjtSensor.mjSENS_FRAMEPOS, mujoco.mjtObj.mjOBJ_XBODY, "trash"
            else:
                meas.type, meas.objtype, meas.objname = mujoco.mjtSensor.mjSENS_JOINTPOS, mujoco.mjtObj.mjOBJ_JOINT, "drawer_slide"
            m, ref = spec.compile(), self.model
            if (m.nq, m.nv, m.na, m.nu, m.nmocap, mujoco.mj_stateSize(m, _FULL)) != (
                    ref.nq, ref.nv, ref.na, ref.nu, ref.nmocap, mujoco.mj_stateSize(ref, _FULL)):
                raise RuntimeError("rollout_model: the model with sensors has another state layout")
            self._rollout_model = m
        return self._rollout_model

    def check_batch(self, stop_poses: np.ndarray, *, threads: int | None = None,
                    max_bytes: int = ROLLOUT_CHUNK_BYTES) -> tuple[np.ndarray, np.ndarray]:
        """Replays the skill from many stop poses at once with `mujoco.rollout` (C++ threads).

        The same MuJoCo steps as `check` (initial states from `reset`, zero warm start as after
        `mj_resetData`, the mocap and finger targets of `ReplaySchedule` as controls), so the values
        agree bit for bit. Rollout stops a trajectory at a MuJoCo warning (e.g. a full constraint
        arena) where `mj_step` goes on; such poses (found by the clock sensor stalling) are redone
        by `check`.

        Args:
          stop_poses: `(M, 7)` wxyz_xyz.
          threads: worker threads, one MjData each (None or 0: `os.cpu_count()`).
          max_bytes: bound on one rollout call's control and sensor arrays; poses are rolled out in
            chunks under it (each trajectory runs whole, so no warm start is lost between chunks).

        Returns:
          success `(M,)` bool and measured values `(M,)` float (see `PhysicsOutcome.value`).
        """
        poses = np.asarray(stop_poses, np.float64).reshape(-1, 7)
        M = len(poses)
        if M == 0:
            return np.zeros(0, bool), np.zeros(0, np.float64)
        m, kind = self.rollout_model(), self.task.kind
        sch = self.schedule(poses)
        K, C = sch.substeps, sch.n_control
        n_mj = C * K
        # the drawer's value is qpos after the last step: the joint sensor of one step more
        nstep = n_mj + (kind == "drawer")
        nu, nmocap, nsens = m.nu, m.nmocap, m.nsensordata
        ncontrol = mujoco.mj_stateSize(m, _CONTROL_SPEC)
        if ncontrol != nu + 7 * nmocap:
            raise RuntimeError(f"unexpected control layout: {ncontrol} != nu + 7 nmocap")
        clock_id, meas_id = (mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, n) for n in ("replay_clock", "replay_measure"))
        clock_adr, meas_adr = int(m.sensor_adr[clock_id]), int(m.sensor_adr[meas_id])
        meas_dim = int(m.sensor_dim[meas_id])  # 3 (framepos) or 1 (jointpos)
        nstate = mujoco.mj_stateSize(m, _FULL)
        x0 = np.empty((M, nstate))
        for i in range(M):
            self.reset(sch.targets[i, 0])
            mujoco.mj_getState(self.model, self.data, x0[i], _FULL)
        mujoco.mj_resetData(self.model, self.data)
        mocap_pos0, mocap_quat0 = self.data.mocap_pos.ravel().copy(), self.data.mocap_quat.ravel().copy()
        ctrl_steps = np.repeat(sch.ctrl, K, axis=0)  # (n_mj, nu)

        per_pose = nstep * (ncontrol + nsens) * 8
        n_chunks = -(-M // max(1, min(M, max_bytes // per_pose)))
        B = -(-M // n_chunks)
        nthread = int(threads) if threads else (os.cpu_count() or 1)
        nthread = max(1, min(nthread, B))
        datas = [mujoco.MjData(m) for _ in range(nthread)]
        vals = np.zeros(M)
        halted = np.zeros(M, bool)
        ia, iq = nu + 3 * self._mocap, nu + 3 * nmocap + 4 * self._mocap
        with mujoco.rollout.Rollout(nthread=nthread if nthread > 1 else 0) as pool:
            for lo in range(0, M, B):
                hi = min(M, lo + B)
                sub = dataclasses.replace(sch, p0=sch.p0[lo:hi], p1=sch.p1[lo:hi])
                pos, quat = sub.mocap()
                ctl = np.empty((hi - lo, nstep, ncontrol))
                ctl[:, :n_mj, :nu] = ctrl_steps
                ctl[:, :n_mj, nu : nu + 3 * nmocap] = mocap_pos0
                ctl[:, :n_mj, nu + 3 * nmocap :] = mocap_quat0
                ctl[:, :n_mj, ia : ia + 3] = pos
                ctl[:, :n_mj, iq : iq + 4] = quat
                ctl[:, n_mj:] = ctl[:, n_mj - 1 : n_mj]
                sens = np.empty((hi - lo, nstep, nsens))
                # skip_checks: no state output is allocated (nstate doubles a step); shapes are ours.
                # chunk_size=1: a trajectory is ~0.1 s, so one per job balances the threads best.
                pool.rollout([m] * (hi - lo), datas, np.ascontiguousarray(x0[lo:hi]), ctl,
                             control_spec=_CONTROL_SPEC, skip_checks=True, nstep=nstep, sensordata=sens,
                             chunk_size=1)
                clock = sens[:, :, clock_adr]
                halted[lo:hi] = clock[:, -1] - clock[:, -2] < 0.5 * m.opt.timestep
                meas = sens[:, :, meas_adr : meas_adr + meas_dim]
                if kind == "grasp":
                    z = meas[:, :, 2]
                    base = z[:, sch.n_settle * K - 1]
                    vals[lo:hi] = z[:, (C - sch.n_end) * K : n_mj].min(1) - base
                elif kind == "drawer":
                    vals[lo:hi] = meas[:, nstep - 1, 0]
                else:
                    vals[lo:hi] = self.bin_distance(meas[:, n_mj - 1])
        for i in np.nonzero(halted)[0]:
            vals[i] = self.check(poses[i]).value
        return self.judge(vals), vals


def check_skill(
    task: Task,
    stop_poses: np.ndarray,
    cfg: PhysicsConfig | None = None,
    *,
    fps: float = 20.0,
    scene: PhysicsScene | None = None,
    threads: int | None = None,
    impl: str = "rollout",
) -> tuple[np.ndarray, np.ndarray, float]:
    """Physics check of many stop poses on the CPU (one compiled model).

    Args:
      task: the task.
      stop_poses: `(M, 7)` wxyz_xyz EEF poses where the policies commanded close.
      cfg: physics settings (used to build the scene when `scene` is None).
      fps: skill control rate.
      scene: a prebuilt `PhysicsScene` to reuse.
      threads: rollout threads; None takes the scene's `cfg.threads` (None or 0 there: all cores).
      impl: "rollout" (`PhysicsScene.check_batch`, MuJoCo's threaded rollout) or "serial" (the
        reference: `PhysicsScene.check` pose by pose); the values agree bit for bit.

    Returns:
      success `(M,)` bool, measured values `(M,)` float (see `PhysicsOutcome.value`), and the
      seconds it took.
    """
    if impl not in CHECK_IMPLS:
        raise ConfigError(f"physics check impl={impl!r} is unknown; use one of {CHECK_IMPLS}")
    t0 = time.perf_counter()
    poses = np.asarray(stop_poses, np.float64).reshape(-1, 7)
    scene = scene or PhysicsScene(task, cfg, fps)
    if impl == "rollout":
        ok, vals = scene.check_batch(poses, threads=threads if threads is not None else scene.cfg.threads)
        return ok, vals, time.perf_counter() - t0
    outs = [scene.check(p) for p in poses]
    ok = np.array([o.success for o in outs], bool)
    vals = np.array([o.value for o in outs], np.float64)
    return ok, vals, time.perf_counter() - t0
