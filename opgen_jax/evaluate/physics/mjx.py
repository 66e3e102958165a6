"""Batched physics check in MJX (MuJoCo XLA): the same replay as `physics.PhysicsScene.check` (its
`schedule`, `judge` and `bin_distance`), vmapped over stop poses and `lax.scan`ned over control steps and substeps, for the GPU.

The model is the CPU scene's MJCF (`build_mjcf`) with one MJX-only change: MJX has no box-cylinder
collision (its pair table lacks it, and every gripper geom is a box), so each cylinder geom becomes a
`_CYL_SIDES`-sided prism mesh of the same height and cross-section area (so the same volume and
mass); boxes then meet it through MJX's convex-convex collider. Everything else (elliptic cone,
impratio, implicitfast, condim 4, solref/solimp, gravcomp, the weld and joint equalities, finger
damping, the drawer's frictionloss) is used as built. MJX's constraint solver and float32 arithmetic
differ from MuJoCo's, so the measured values agree with the CPU path only loosely (see the tests).
"""

from __future__ import annotations

import functools
import time

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from opgen_jax.evaluate.config import PhysicsConfig
from opgen_jax.evaluate.physics.scene import PhysicsScene
from opgen_jax.world.task import Task

__all__ = ["check_skill_mjx", "mjx_model"]

_CYL_SIDES = 16


def _prism_vertices(radius: float, half_height: float, sides: int) -> np.ndarray:
    # circumradius with the circle's area: sides/2 * R^2 sin(2 pi / sides) = pi r^2
    R = radius * np.sqrt(2.0 * np.pi / (sides * np.sin(2.0 * np.pi / sides)))
    a = 2.0 * np.pi * np.arange(sides) / sides
    ring = np.stack([R * np.cos(a), R * np.sin(a)], -1)
    top = np.concatenate([ring, np.full((sides, 1), half_height)], -1)
    bot = np.concatenate([ring, np.full((sides, 1), -half_height)], -1)
    return np.concatenate([top, bot]).astype(np.float64)


def mjx_model(scene: PhysicsScene) -> mujoco.MjModel:
    """The scene's model for MJX: its MJCF with every cylinder geom as an equal-volume prism mesh.

    Geom, body, joint and mocap indices are those of `scene.model`.
    """
    spec = mujoco.MjSpec.from_string(scene.xml)
    for i, g in enumerate(spec.geoms):
        if g.type == mujoco.mjtGeom.mjGEOM_CYLINDER:
            name = f"mjx_cyl_{i}"
            mesh = spec.add_mesh()
            mesh.name = name
            mesh.uservert = _prism_vertices(float(g.size[0]), float(g.size[1]), _CYL_SIDES).ravel().tolist()
            g.type = mujoco.mjtGeom.mjGEOM_MESH
            g.meshname = name
    m = spec.compile()
    ref = scene.model
    if (m.nbody, m.ngeom, m.nq, m.nu, m.nmocap) != (ref.nbody, ref.ngeom, ref.nq, ref.nu, ref.nmocap):
        raise RuntimeError("mjx_model: the converted model's layout differs from the CPU scene's")
    return m


@functools.partial(jax.jit, static_argnames=("substeps", "kind", "mocap", "body", "drawer_q"))
def _replay(mx, d0, p0, p1, ctrl, *, substeps: int, kind: str, mocap: int, body: int, drawer_q: int):
    """All poses' replays: `d0` batched (M,), `p0`/`p1` (M, C, 7) per control step, `ctrl` (C, nu).

    Returns per control step (M, C): the smallest and the last measurement over its substeps, and
    the final body position (M, 3).
    """

    def measure(d):
        if kind == "grasp":
            return d.xipos[body, 2]
        if kind == "drawer":
            return d.qpos[drawer_q]
        return jnp.zeros((), d.qpos.dtype)

    def one(d, p0s, p1s):
        def control(d, xs):
            a, b, c = xs
            d = d.replace(ctrl=c)

            def sub(d, k):
                s = k / substeps
                q = (1.0 - s) * a[:4] + s * b[:4]
                d = d.replace(mocap_quat=d.mocap_quat.at[mocap].set(q / jnp.linalg.norm(q)),
                              mocap_pos=d.mocap_pos.at[mocap].set((1.0 - s) * a[4:7] + s * b[4:7]))
                d = mjx.step(mx, d)
                return d, measure(d)

            d, vals = jax.lax.scan(sub, d, jnp.arange(1, substeps + 1, dtype=p0s.dtype))
            return d, (jnp.min(vals), vals[-1])

        d, (lo, last) = jax.lax.scan(control, d, (p0s, p1s, ctrl))
        return lo, last, d.xpos[body]

    return jax.vmap(one)(d0, p0, p1)


def _initial_states(scene: PhysicsScene, targets: np.ndarray):
    qpos, mpos, mquat, ctrl = [], [], [], []
    for t in targets:
        scene.reset(t[0])
        d = scene.data
        qpos.append(d.qpos.copy())
        mpos.append(d.mocap_pos.copy())
        mquat.append(d.mocap_quat.copy())
        ctrl.append(d.ctrl.copy())
    return tuple(np.stack(x) for x in (qpos, mpos, mquat, ctrl))


def check_skill_mjx(
    task: Task,
    stop_poses: np.ndarray,
    cfg: PhysicsConfig | None = None,
    *,
    fps: float = 20.0,
    scene: PhysicsScene | None = None,
    chunk: int | None = None,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Physics check of many stop poses in MJX, batched (same contract as `physics.check_skill`).

    Args:
      task: the task.
      stop_poses: `(M, 7)` wxyz_xyz EEF poses where the policies commanded close.
      cfg: physics settings.
      fps: skill control rate.
      scene: a prebuilt `PhysicsScene` to reuse (its CPU data is used to build the initial states;
        the MJX model is cached on it).
      chunk: poses per batched call (None: all at once); the last chunk is padded to the same size,
        so every chunk reuses one compiled function.

    Returns:
      success `(M,)` bool, measured values `(M,)` float (see `PhysicsOutcome.value`), and the
      seconds it took (compilation included).
    """
    t0 = time.perf_counter()
    poses = np.asarray(stop_poses, np.float64).reshape(-1, 7)
    scene = scene or PhysicsScene(task, cfg, fps)
    task, M = scene.task, len(poses)
    if M == 0:
        return np.zeros(0, bool), np.zeros(0, np.float64), time.perf_counter() - t0
    cache = getattr(scene, "_mjx_cache", None)
    if cache is None:
        m = mjx_model(scene)
        mx = mjx.put_model(m)
        dx = mjx.put_data(m, mujoco.MjData(m))
        cache = scene._mjx_cache = (mx, dx)
    mx, dx = cache
    sch = scene.schedule(poses)  # the serial path's segments, gripper commands and phase lengths
    p0, p1, ctrl, n_settle, n_end = sch.p0, sch.p1, sch.ctrl, sch.n_settle, sch.n_end
    qpos, mpos, mquat, ctrl0 = _initial_states(scene, sch.targets)
    B = M if chunk is None else max(1, min(int(chunk), M))
    n_chunks = -(-M // B)
    pad = n_chunks * B - M

    def padded(x):
        return np.concatenate([x, np.repeat(x[-1:], pad, 0)]) if pad else x

    qpos, mpos, mquat, ctrl0, p0, p1 = map(padded, (qpos, mpos, mquat, ctrl0, p0, p1))
    fdt = dx.qpos.dtype
    kind = task.kind
    body = scene._body["object" if kind == "grasp" else "trash"] if kind != "drawer" else 0
    lo_all, last_all, pos_all = [], [], []
    for c in range(n_chunks):
        sl = slice(c * B, (c + 1) * B)
        d0 = jax.vmap(lambda q, mp, mq, u: dx.replace(qpos=q, mocap_pos=mp, mocap_quat=mq, ctrl=u))(
            jnp.asarray(qpos[sl], fdt), jnp.asarray(mpos[sl], fdt), jnp.asarray(mquat[sl], fdt),
            jnp.asarray(ctrl0[sl], fdt))
        lo, last, pos = _replay(mx, d0, jnp.asarray(p0[sl], fdt), jnp.asarray(p1[sl], fdt),
                                jnp.asarray(ctrl, fdt), substeps=sch.substeps, kind=kind,
                                mocap=int(scene._mocap), body=int(body),
                                drawer_q=int(scene._drawer_q if scene._drawer_q is not None else 0))
        lo_all.append(np.asarray(lo, np.float64))
        last_all.append(np.asarray(last, np.float64))
        pos_all.append(np.asarray(pos, np.float64))
    lo, last, pos = (np.concatenate(x)[:M] for x in (lo_all, last_all, pos_all))
    if kind == "grasp":
        vals = lo[:, -n_end:].min(1) - last[:, n_settle - 1]
    elif kind == "drawer":
        vals = last[:, -1]
    else:
        vals = scene.bin_distance(pos)
    ok = scene.judge(vals)
    return np.asarray(ok, bool), np.asarray(vals, np.float64), time.perf_counter() - t0
