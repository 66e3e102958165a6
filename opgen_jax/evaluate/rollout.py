"""Batched closed-loop rollouts: render all views, call the policy once, execute 4 actions, re-plan."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np
import trimesh
from scipy.spatial.transform import Rotation
from tqdm.auto import tqdm

from opgen_jax.collision import EEFSpheres, WarpMesh, eef_sphere_centres, eef_spheres
from opgen_jax.errors import ConfigError
from opgen_jax.evaluate.simulator import Simulator
from opgen_jax.geometry import pose6_to_se3, relative, rotation_angle, se3_to_pose6, slerp

__all__ = ["PolicyFn", "RolloutResult", "CollisionChecker", "rollout", "oracle_policy", "label_replay_policy", "advance"]

PolicyFn = Callable[[np.ndarray, jax.Array], jax.Array]
"""`policy_fn(images (N, H, W, 3) uint8, key) -> (N, A, 7)` relative EEF actions
[t, angle-axis, gripper] in the EEF frame (e.g. `Policy.act`)."""


@dataclasses.dataclass
class RolloutResult:
    """Outcome of `N` rollouts (numpy arrays).

    Attributes:
      success: `(N,)` bool: closed within `success_radius` of the bottleneck.
      closed: `(N,)` bool: the policy commanded close (else the step limit ended it).
      distance: `(N,)` to-go distance, m: EEF position to bottleneck position at the stop.
      angle_deg: `(N,)` rotation error to the bottleneck at the stop, degrees.
      lateral: `(N,)` the stop's offset from the bottleneck across its approach axis (the
        bottleneck frame's xy), m.
      axial: `(N,)` the stop's coordinate along that axis (bottleneck frame z), m: negative
        before the bottleneck, positive past it.
      offset_xy: `(N, 2)` the stop's sideways offset, signed: its x and y in the bottleneck frame, m
        (`lateral` is its norm).
      turn_deg: `(N, 3)` the stop's orientation against the bottleneck's as a rotation vector in
        the bottleneck frame, degrees (`angle_deg` is its norm): a turn about the frame's x or y
        tilts the camera, which shifts the view as a sideways offset does.
      nearest: `(N,)` the smallest distance to the bottleneck position over the rollout, m (the
        start included; at most `distance`).
      nearest_angle_deg: `(N,)` the rotation error at that nearest pose, degrees.
      angle_at: `{radius (m): (N,)}` the rotation error (degrees) at each rollout's first pose
        within `radius` of the bottleneck position, NaN where it never came that near; radii
        `ANGLE_RADII_M`. Only with `record_trajectory` (else None).
      steps: `(N,)` motion steps executed (20 Hz actions).
      collision: `(N,)` bool: an EEF sphere penetrated the true object or the table at some pose.
      first_collision_step: `(N,)` step index of the first colliding pose, -1 if none.
      out_of_view: `(N,)` observed frames whose object mask was (nearly) empty.
      frames: `(N,)` frames observed (one per control cycle).
      final_poses: `(N, 7)` wxyz_xyz EEF pose at the stop.
      trajectory: `(N, max_steps + 1, 7)` EEF poses per step (padded with the final pose), or None.
      timings: seconds spent rendering, in the policy, integrating and checking collisions.
    """

    success: np.ndarray
    closed: np.ndarray
    distance: np.ndarray
    angle_deg: np.ndarray
    steps: np.ndarray
    collision: np.ndarray
    first_collision_step: np.ndarray
    out_of_view: np.ndarray
    frames: np.ndarray
    final_poses: np.ndarray
    trajectory: np.ndarray | None = None
    timings: dict = dataclasses.field(default_factory=dict)
    lateral: np.ndarray | None = None
    axial: np.ndarray | None = None
    nearest: np.ndarray | None = None
    nearest_angle_deg: np.ndarray | None = None
    angle_at: dict | None = None
    offset_xy: np.ndarray | None = None
    turn_deg: np.ndarray | None = None


class CollisionChecker:
    """Exact EEF-sphere collision test against the TRUE object mesh (warp) and the table z = 0.

    Args:
      mesh: the true object, world frame.
      spheres: the EEF sphere model, default `eef_spheres()`.
      margin: penetration depth (m) beyond which a sphere counts as colliding.
      table: also test the table plane z = 0.
      device: warp device.
    """

    def __init__(
        self,
        mesh: trimesh.Trimesh,
        spheres: EEFSpheres | None = None,
        *,
        margin: float = 0.001,
        table: bool = True,
        device: str | None = None,
    ):
        self.warp_mesh = WarpMesh(mesh, device=device)
        self.spheres = spheres if spheres is not None else eef_spheres()
        self.radii = np.asarray(self.spheres.radii, np.float32)
        self.margin = float(margin)
        self.table = table
        self._centres = jax.jit(lambda p: eef_sphere_centres(jaxlie.SE3(p), self.spheres))

    def clearance(self, eef_poses: np.ndarray) -> np.ndarray:
        """`(M, 7)` EEF poses -> `(M,)` smallest sphere clearance over object and table, m."""
        poses = np.asarray(eef_poses, np.float32).reshape(-1, 7)
        if len(poses) == 0:
            return np.zeros(0, np.float32)
        c = np.asarray(self._centres(jnp.asarray(poses)))  # (M, S, 3)
        clear = self.warp_mesh.query(c) - self.radii
        if self.table:
            clear = np.minimum(clear, c[..., 2] - self.radii)
        return clear.min(axis=-1)

    def collides(self, eef_poses: np.ndarray) -> np.ndarray:
        """`(M, 7)` EEF poses -> `(M,)` bool, penetration deeper than `margin`."""
        return self.clearance(eef_poses) < -self.margin


ANGLE_RADII_M = (0.08, 0.05, 0.03)
"""Distances at which `RolloutResult.angle_at` reads the rotation error: does a rollout turn
towards the bottleneck's orientation as it closes in, as its training trajectories do?"""


def _angle_at(traj: np.ndarray, steps: np.ndarray, T_b: jaxlie.SE3) -> dict:
    """`{radius: (N,) rotation error (deg) at the first step within radius, NaN if none}`."""
    N, S = traj.shape[:2]
    P = jaxlie.SE3(jnp.asarray(traj.reshape(-1, 7), jnp.float32))
    d = np.linalg.norm(np.asarray(traj[..., 4:7], np.float64) - np.asarray(T_b.translation(), np.float64), axis=-1)
    ang = np.degrees(np.asarray(rotation_angle(P, T_b))).reshape(N, S)
    reached = np.arange(S)[None] <= np.asarray(steps)[:, None]  # poses after the stop are padding
    out = {}
    for r in ANGLE_RADII_M:
        inside = reached & (d < r)
        first = np.argmax(inside, axis=1)
        out[r] = np.where(inside.any(axis=1), ang[np.arange(N), first], np.nan)
    return out


def _advance_one(E, actions, steps, done, max_steps, threshold):
    """Executes up to `A` actions of one rollout kinematically; stops at close or at the step limit.

    A close command (gripper > threshold) ends the rollout at the CURRENT pose: the action label
    g_i refers to pose E_i (docs/architecture.md §1), so its motion part is not executed.
    """

    def step(carry, a):
        E, steps, done, closed = carry
        close = a[6] > threshold
        stop_now = (~done) & close
        move = (~done) & (~close)
        E_next = jaxlie.SE3(E) @ pose6_to_se3(a[:6])
        E = jnp.where(move, E_next.wxyz_xyz, E)
        steps = steps + move.astype(steps.dtype)
        closed = closed | stop_now
        done = done | stop_now | (steps >= max_steps)
        return (E, steps, done, closed), (E, move)

    (E, steps, done, closed), (poses, moved) = jax.lax.scan(step, (E, steps, done, jnp.zeros((), bool)), actions)
    return E, steps, done, closed, poses, moved


@jax.jit
def advance(E, actions, steps, done, max_steps, threshold):
    """Batched `_advance_one`: `E (N, 7)`, `actions (N, A, 7)`, `steps (N,)` int32, `done (N,)` bool.

    Returns:
      new poses `(N, 7)`, steps, done, closed-this-cycle `(N,)`, the poses after each action
      `(N, A, 7)` and whether each action moved `(N, A)`.
    """
    return jax.vmap(_advance_one, in_axes=(0, 0, 0, 0, None, None))(E, actions, steps, done, max_steps, threshold)


def rollout(
    policy_fn: PolicyFn,
    simulator: Simulator,
    starts: np.ndarray,
    key: jax.Array,
    *,
    bottleneck: np.ndarray,
    max_steps: int = 300,
    success_radius: float = 0.01,
    close_threshold: float = 0.5,
    collision: CollisionChecker | None = None,
    out_of_view_min_pixels: int = 8,
    record_trajectory: bool = False,
    progress: str | None = None,
) -> RolloutResult:
    """Runs `N` closed-loop rollouts stepped together.

    Each control cycle renders all `N` wrist views in one render call, calls `policy_fn` once for
    the batch, executes the returned actions kinematically (`E <- E @ exp(a[:6])`, one per 20 Hz
    step) and re-plans. Finished rollouts stay in the batch (frozen) so the policy always sees
    the same batch shape (one compilation). A rollout ends when the policy commands close
    (success iff within `success_radius` of the bottleneck) or after `max_steps` motion steps.

    Args:
      policy_fn: see `PolicyFn`.
      simulator: the visual simulator.
      starts: `(N, 7)` wxyz_xyz start EEF poses.
      key: PRNG key, split once per control cycle for the policy.
      bottleneck: `(7,)` wxyz_xyz target EEF pose.
      max_steps: step limit.
      success_radius: success distance, m.
      close_threshold: gripper value above which the policy commands close.
      collision: the collision checker (None: no collision test).
      out_of_view_min_pixels: frames whose mask has fewer pixels count as out of view.
      record_trajectory: keep every step's pose.
      progress: label of a tqdm bar over the `N * max_steps` steps (a finished rollout counts
        all its remaining steps); None shows none.

    Returns:
      `RolloutResult`.
    """
    starts = np.asarray(starts, np.float32)
    if starts.ndim != 2 or starts.shape[1] != 7:
        raise ValueError(f"rollout: starts must be (N, 7) wxyz_xyz, got {starts.shape}")
    if max_steps < 1:
        raise ConfigError(f"eval.max_steps must be >= 1, got {max_steps}")
    N = len(starts)
    t = {"render_s": 0.0, "policy_s": 0.0, "integrate_s": 0.0, "collision_s": 0.0}
    E = jnp.asarray(starts)
    steps = jnp.zeros(N, jnp.int32)
    done = jnp.zeros(N, bool)
    closed = np.zeros(N, bool)
    collided = np.zeros(N, bool)
    first_hit = np.full(N, -1, np.int64)
    oov = np.zeros(N, np.int64)
    frames = np.zeros(N, np.int64)
    traj = np.repeat(starts[:, None], max_steps + 1, axis=1) if record_trajectory else None
    b = np.asarray(bottleneck, np.float64)
    nearest = np.linalg.norm(starts[:, 4:7] - b[4:7], axis=-1).astype(np.float64)
    nearest_pose = starts.astype(np.float64).copy()
    max_steps_a = jnp.asarray(max_steps, jnp.int32)
    thr = jnp.asarray(close_threshold, jnp.float32)
    if collision is not None and N:
        t0 = time.perf_counter()
        hit0 = collision.collides(starts)
        collided |= hit0
        first_hit[hit0] = 0
        t["collision_s"] += time.perf_counter() - t0
    cycles = 0
    bar = tqdm(total=N * max_steps, desc=progress, unit="step", disable=progress is None, leave=False)
    while N and not bool(np.all(np.asarray(done))):
        active = ~np.asarray(done)
        t0 = time.perf_counter()
        obs = simulator.observe(np.asarray(E))
        t1 = time.perf_counter()
        key, k_pol = jax.random.split(key)
        actions = jnp.asarray(policy_fn(obs.images, k_pol), jnp.float32)
        actions.block_until_ready()
        t2 = time.perf_counter()
        if actions.ndim != 3 or actions.shape[0] != N or actions.shape[2] != 7:
            raise ConfigError(f"policy_fn must return (N={N}, A, 7) actions, got {tuple(actions.shape)}")
        frames += active
        oov += active & (obs.masks.reshape(N, -1).sum(axis=1) < out_of_view_min_pixels)
        steps_before = np.asarray(steps)
        E, steps, done, closed_now, poses, moved = advance(E, actions, steps, done, max_steps_a, thr)
        poses, moved = np.asarray(poses), np.asarray(moved)
        closed |= np.asarray(closed_now)
        t3 = time.perf_counter()
        # moved actions are consecutive from the first one, so action j lands on step before + j + 1
        step_idx = steps_before[:, None] + np.arange(1, moved.shape[1] + 1)[None]
        if record_trajectory and moved.any():
            r, j = np.nonzero(moved)
            traj[r, step_idx[r, j]] = poses[r, j]
        if moved.any():  # the nearest pose so far, among the poses actually reached
            dp = np.where(moved, np.linalg.norm(poses[..., 4:7] - b[4:7], axis=-1), np.inf)
            j = np.argmin(dp, axis=1)
            better = dp[np.arange(N), j] < nearest
            nearest[better] = dp[np.arange(N), j][better]
            nearest_pose[better] = poses[np.arange(N), j][better]
        if collision is not None and moved.any():
            # all N * A poses, a fixed shape (no re-tracing); the ones that did not move are ignored
            hit_all = collision.collides(poses.reshape(-1, 7)).reshape(moved.shape) & moved
            r, j = np.nonzero(moved)
            hit = hit_all[r, j]
            for rr, ss in zip(r[hit], step_idx[r, j][hit], strict=True):
                first_hit[rr] = ss if first_hit[rr] < 0 else min(first_hit[rr], ss)
            collided[r[hit]] = True
        t4 = time.perf_counter()
        t["render_s"] += t1 - t0
        t["policy_s"] += t2 - t1
        t["integrate_s"] += t3 - t2
        t["collision_s"] += t4 - t3
        cycles += 1
        bar.update(int(np.where(np.asarray(done), max_steps, np.asarray(steps)).sum()) - bar.n)
    bar.close()
    final = np.asarray(E, np.float64)
    steps_np = np.asarray(steps)
    if record_trajectory:
        for i in range(N):  # pad after the stop with the final pose, for videos
            traj[i, steps_np[i] + 1 :] = final[i]
    dist = np.linalg.norm(final[:, 4:7] - b[4:7], axis=-1)
    T_b = jaxlie.SE3(jnp.asarray(b, jnp.float32))
    ang = np.degrees(np.asarray(rotation_angle(jaxlie.SE3(jnp.asarray(final, jnp.float32)), T_b)))
    ang_near = np.degrees(np.asarray(rotation_angle(jaxlie.SE3(jnp.asarray(nearest_pose, jnp.float32)), T_b)))
    # the stop in the bottleneck's frame, float64 (the offsets of interest are millimetres)
    R_b = Rotation.from_quat(b[:4], scalar_first=True).as_matrix()
    local = (final[:, 4:7] - b[4:7]) @ R_b
    R_f = Rotation.from_quat(np.asarray(final[:, :4], np.float64), scalar_first=True).as_matrix()
    turn = np.degrees(Rotation.from_matrix(R_b.T @ R_f).as_rotvec()) if N else np.zeros((0, 3))
    angle_at = None
    if record_trajectory and N:
        angle_at = _angle_at(traj, steps_np, T_b)
    t["cycles"] = cycles
    return RolloutResult(
        success=closed & (dist < success_radius),
        closed=closed,
        distance=dist,
        angle_deg=np.broadcast_to(ang, (N,)).astype(np.float64),
        steps=steps_np.astype(np.int64),
        collision=collided,
        first_collision_step=first_hit,
        out_of_view=oov,
        frames=frames,
        final_poses=final,
        trajectory=traj,
        lateral=np.linalg.norm(local[:, :2], axis=-1),
        axial=local[:, 2].copy(),
        offset_xy=local[:, :2].copy(),
        turn_deg=turn,
        nearest=nearest,  # the stop is among the poses reached: at most `distance`
        nearest_angle_deg=np.broadcast_to(ang_near, (N,)).astype(np.float64),
        angle_at=angle_at,
        timings=t,
    )


def _oracle_one(E, target, step_m, step_rad, radius, horizon: int):
    """`horizon` actions from E along the straight (SLERP) path to `target`, close within `radius`."""
    T0, T1 = jaxlie.SE3(E), jaxlie.SE3(target)
    dp = jnp.linalg.norm(T1.translation() - T0.translation())
    ang = rotation_angle(T0, T1)
    n = jnp.maximum(jnp.ceil(jnp.maximum(dp / step_m, ang / step_rad)), 1.0)
    s = jnp.clip(jnp.arange(horizon + 1, dtype=jnp.float32) / n, 0.0, 1.0)
    P = jax.vmap(lambda si: slerp(T0, T1, si).wxyz_xyz)(s)
    a6 = jax.vmap(lambda p, q: se3_to_pose6(relative(jaxlie.SE3(p), jaxlie.SE3(q))))(P[:-1], P[1:])
    g = (jnp.linalg.norm(P[:-1, 4:7] - T1.translation(), axis=-1) < radius).astype(jnp.float32)
    return jnp.concatenate([a6, g[:, None]], axis=-1)


def oracle_policy(
    simulator: Simulator,
    target: np.ndarray,
    *,
    step_m: float = 0.01,
    step_rad: float = 0.05,
    radius: float = 0.005,
    horizon: int = 4,
) -> PolicyFn:
    """A privileged policy that ignores the images: it reads the poses the simulator just rendered
    (`simulator.last_poses`) and moves along the straight line (SLERP on the rotation) to `target`
    at most `step_m` / `step_rad` per step, commanding close once within `radius` of it.

    It is the ground-truth path for an obstacle-free approach; aimed through the object it is the
    collision test's culprit. Deterministic: the key is unused.

    Returns:
      `policy_fn(images, key) -> (N, horizon, 7)`.
    """
    tgt = jnp.asarray(np.asarray(target, np.float32))
    fn = jax.jit(jax.vmap(lambda e: _oracle_one(e, tgt, step_m, step_rad, radius, horizon)))
    return _from_rendered_poses(simulator, fn, "oracle_policy")


def _from_rendered_poses(simulator: Simulator, fn, name: str) -> PolicyFn:
    """A `PolicyFn` that ignores the images and key and applies `fn` to the `(N, 7)` poses the
    simulator just rendered (`simulator.last_poses`): the privileged policies' common part."""

    def policy_fn(images, key):
        del images, key
        if simulator.last_poses is None:
            raise RuntimeError(f"{name}: the simulator has not rendered any pose yet")
        return fn(jnp.asarray(simulator.last_poses, jnp.float32))

    return policy_fn


def label_replay_policy(
    simulator: Simulator,
    eef_poses: np.ndarray,
    actions: np.ndarray,
    *,
    rot_weight_m: float = 0.02,
    record: list | None = None,
) -> PolicyFn:
    """A privileged policy that memorises a dataset perfectly: at the pose the simulator just
    rendered (`simulator.last_poses`) it returns the action chunk of the dataset's nearest pose,
    nearest by position distance + `rot_weight_m` x rotation angle (rad).

    It is what a policy reproducing its labels exactly does (the chunk's relative motions executed
    from where it is, its gripper labels as they are), so its stops are the ceiling the labels
    themselves set on the 1 cm criterion, whatever the images. A diagnostic only: it reads the
    true pose. Deterministic: the key is unused.

    Args:
      simulator: the simulator whose rendered poses it reads.
      eef_poses: `(K, 7)` wxyz_xyz dataset poses.
      actions: `(K, H, 7)` their action chunks (`augment.stage.label_trajectories`).
      rot_weight_m: metres per radian of rotation in the nearest-pose distance.
      record: if given, each call appends `(poses (N, 7), position distance (N,) m, angle (N,) rad)`:
        where the policy was and how far its nearest dataset pose lay (a diagnostic of how well
        the dataset covers the states the rollouts visit).

    Returns:
      `policy_fn(images, key) -> (N, H, 7)`.
    """
    P = jnp.asarray(np.asarray(eef_poses, np.float32))
    A = jnp.asarray(np.asarray(actions, np.float32))
    if P.ndim != 2 or P.shape[1] != 7 or A.ndim != 3 or A.shape[0] != P.shape[0] or A.shape[2] != 7:
        raise ValueError(f"label_replay_policy: eef_poses must be (K, 7) and actions (K, H, 7), got "
                         f"{tuple(P.shape)} and {tuple(np.shape(actions))}")

    @jax.jit
    def nearest(E):
        dp = jnp.linalg.norm(E[:, None, 4:7] - P[None, :, 4:7], axis=-1)
        dot = jnp.abs(jnp.einsum("nq,kq->nk", E[:, :4], P[:, :4]))
        ang = 2.0 * jnp.arccos(jnp.clip(dot, 0.0, 1.0))
        i = jnp.argmin(dp + rot_weight_m * ang, axis=1)
        rows = jnp.arange(E.shape[0])
        return A[i], dp[rows, i], ang[rows, i]

    def act(E):
        a, d, g = nearest(E)
        if record is not None:
            record.append((np.asarray(E), np.asarray(d), np.asarray(g)))
        return a

    return _from_rendered_poses(simulator, act, "label_replay_policy")
