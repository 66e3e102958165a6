"""Trajectory statistics that explain an ATG variant's result (Table II): view, focus, turning.

Everything here uses what the method has: the generated mesh it planned with, the object centre
estimate and the camera calibration and intrinsics of the demonstration. Collisions with the true
object are an evaluation statistic that the pipeline adds (`collision_fraction` in
`atg/stats.json`); the planner's own collisions against the generated mesh are
`generate_trajectories`'s `collision_fraction` (renamed `collision_fraction_planning_mesh` there).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np
import trimesh

from opgen_jax.atg.curves import geodesic_rotation
from opgen_jax.geometry import Intrinsics, optical_axis_distance

__all__ = ["NEAR_GOAL_M", "trajectory_stats", "object_points", "step_angles"]

# Rotation per step is measured where the policy's last centimetres are decided: 3-8 cm from the
# bottleneck (issue 16's measurement window), outside the straight approach's fixed orientation.
NEAR_GOAL_M = (0.03, 0.08)
_NUM_OBJECT_POINTS = 256


def object_points(mesh: trimesh.Trimesh, count: int = _NUM_OBJECT_POINTS) -> np.ndarray:
    """`(count, 3)` points on the mesh surface, area-uniform, seeded (deterministic)."""
    pts, _ = trimesh.sample.sample_surface(mesh, count, seed=0)
    return np.asarray(pts, np.float32)


@jax.jit
def _view(poses, T_eef_cam, target, points, fx, fy, cx, cy, w, h):
    """Per pose: centre in the image, fraction of `points` in the image, axis miss distance."""
    T_wc = jaxlie.SE3(poses) @ jaxlie.SE3(T_eef_cam)

    def inside(X):  # X (*, 3) world -> (n, *) bool
        p = jaxlie.SE3(T_wc.wxyz_xyz[:, None, :]).inverse() @ X[None]
        z = p[..., 2]
        u = fx * p[..., 0] / jnp.maximum(z, 1e-6) + cx
        v = fy * p[..., 1] / jnp.maximum(z, 1e-6) + cy
        return (z > 1e-3) & (u >= 0) & (u < w) & (v >= 0) & (v < h)

    centre_in = inside(target[None])[:, 0]
    frac = jnp.mean(inside(points), axis=-1)
    miss = optical_axis_distance(T_wc, target)
    return centre_in, frac, miss


@jax.jit
def step_angles(wxyz):
    R0, R1 = jaxlie.SO3(wxyz[:-1]), jaxlie.SO3(wxyz[1:])
    return jnp.linalg.norm((R0.inverse() @ R1).log(), axis=-1)


@jax.jit
def _jitter(prev, mid, nxt):
    """Angle of each orientation `mid` from the midpoint SLERP of its neighbours `prev`, `nxt`
    (`(n, 4)` wxyz each), `(n,)`.

    Second order in the step for a smooth orientation profile; of the order of the perturbation
    for one perturbed independently at every point (`mp_vrf`).
    """
    R0, R1, R2 = jaxlie.SO3(prev), jaxlie.SO3(mid), jaxlie.SO3(nxt)
    half = R0 @ jaxlie.SO3.exp(0.5 * (R0.inverse() @ R2).log())
    return jnp.linalg.norm((half.inverse() @ R1).log(), axis=-1)


@jax.jit
def _geodesic_deviation(wxyz, start, goal, u):
    """Angle of each orientation from its episode's start-goal geodesic at fraction `u`: `(n, 4)`
    orientations, `(n, 7)` start and goal poses per row, `(n,)` fractions."""
    R = geodesic_rotation(start, goal, u[:, None])
    return jnp.linalg.norm((R.inverse() @ jaxlie.SO3(wxyz)).log(), axis=-1)


def _episode_rows(ends: np.ndarray, approach_points: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Indices of the planned poses (each episode without its last `approach_points`) and, per
    row, its episode's first and last planned pose: `(rows, first, last)`, episodes shorter than 2
    left out. One gather for all episodes: their lengths differ, and a jitted call per episode
    compiled once per length (92 of the ATG stage's 158 s at 2000 points on a CPU)."""
    starts = np.concatenate([[0], ends[:-1]]).astype(np.int64)
    stops = ends.astype(np.int64) - approach_points
    keep = stops - starts >= 2
    starts, stops = starts[keep], stops[keep]
    lengths = stops - starts
    rows = np.concatenate([np.arange(a, b) for a, b in zip(starts, stops, strict=True)]) if len(starts) else np.zeros(0, np.int64)
    return rows, np.repeat(starts, lengths), np.repeat(stops - 1, lengths)


def _pct(x: np.ndarray, q: float) -> float:
    return float(np.percentile(x, q)) if x.size else float("nan")


def _mean(x: np.ndarray) -> float:
    return float(np.mean(x)) if x.size else float("nan")


def trajectory_stats(
    poses: np.ndarray,
    episode_ends: np.ndarray,
    bottleneck: np.ndarray,
    target: np.ndarray,
    T_eef_cam: np.ndarray,
    intrinsics: Intrinsics,
    points: np.ndarray,
    approach_points: int = 0,
) -> dict:
    """The statistics of issue 16 item 3 over a variant's trajectories.

    Args:
      poses: `(K, 7)` wxyz_xyz EEF poses, episodes one after another.
      episode_ends: `(n,)` exclusive ends.
      bottleneck: `(7,)` the bottleneck pose.
      target: `(3,)` the object centre estimate.
      T_eef_cam: `(7,)` camera calibration.
      intrinsics: the wrist camera's intrinsics.
      points: `(P, 3)` points on the generated mesh (`object_points`).
      approach_points: poses of each episode's straight approach at its end (excluded from the
        geodesic deviation, whose reference ends at the pre-grasp pose).

    Returns:
      A flat dict: `in_view_fraction` (poses whose object centre projects inside the image),
      `object_in_view_fraction` (mean fraction of the generated mesh's surface points inside the
      image; frustum only, no occlusion), `axis_miss_{median,mean,p95}_m` (distance of the object
      centre from the camera's optical axis), `rot_step_{mean,p95}_deg` and
      `rot_step_near_goal_{mean,p95}_deg` (rotation between consecutive poses; near goal: both
      poses 3-8 cm from the bottleneck), `geodesic_deviation_{mean,max}_deg` (angle of each
      planned pose from the start-goal geodesic at its arc-length fraction),
      `rot_jitter_median_deg` (angle of each planned orientation from the midpoint SLERP of its
      neighbours: near 0 for a smooth profile, a few degrees for per-point perturbations).
    """
    poses = np.asarray(poses, np.float32)
    ends = np.asarray(episode_ends, np.int64)
    centre_in, frac, miss = (np.asarray(a) for a in _view(
        jnp.asarray(poses), jnp.asarray(T_eef_cam, jnp.float32), jnp.asarray(target, jnp.float32),
        jnp.asarray(points, jnp.float32), intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy,
        intrinsics.width, intrinsics.height))
    ang = np.rad2deg(np.asarray(step_angles(jnp.asarray(poses[:, :4]))))
    same = np.ones(len(ang), bool)
    same[ends[:-1] - 1] = False  # the step from one episode's end to the next one's start
    d = np.linalg.norm(poses[:, 4:7] - np.asarray(bottleneck, np.float32)[4:7], axis=-1)
    near = same & (d[:-1] >= NEAR_GOAL_M[0]) & (d[:-1] <= NEAR_GOAL_M[1]) & (d[1:] >= NEAR_GOAL_M[0]) \
        & (d[1:] <= NEAR_GOAL_M[1])
    rows, first, last = _episode_rows(ends, approach_points)
    dev = jit = np.zeros(0)
    if len(rows):
        # arc-length fraction of each planned pose along its episode's planned part
        step = np.zeros(len(poses), np.float64)
        step[1:] = np.linalg.norm(np.diff(poses[:, 4:7].astype(np.float64), axis=0), axis=-1)
        cum = np.cumsum(step)
        total = cum[last] - cum[first]
        u = ((cum[rows] - cum[first]) / np.maximum(total, 1e-9)).astype(np.float32)
        dev = np.rad2deg(np.asarray(_geodesic_deviation(jnp.asarray(poses[rows, :4]), jnp.asarray(poses[first]),
                                                        jnp.asarray(poses[last]), jnp.asarray(u))))
        inner = (rows > first) & (rows < last)  # interior poses: both neighbours in the same episode
        r = rows[inner]
        if len(r):
            jit = np.rad2deg(np.asarray(_jitter(jnp.asarray(poses[r - 1, :4]), jnp.asarray(poses[r, :4]),
                                                jnp.asarray(poses[r + 1, :4]))))
    return {
        "in_view_fraction": float(np.mean(centre_in)),
        "object_in_view_fraction": float(np.mean(frac)),
        "axis_miss_median_m": float(np.median(miss)),
        "axis_miss_mean_m": float(np.mean(miss)),
        "axis_miss_p95_m": _pct(miss, 95),
        "rot_step_mean_deg": _mean(ang[same]),
        "rot_step_p95_deg": _pct(ang[same], 95),
        "rot_step_near_goal_mean_deg": _mean(ang[near]),
        "rot_step_near_goal_p95_deg": _pct(ang[near], 95),
        "rot_steps_near_goal": int(near.sum()),
        "geodesic_deviation_mean_deg": _mean(dev),
        "geodesic_deviation_max_deg": float(dev.max()) if dev.size else float("nan"),
        "rot_jitter_median_deg": float(np.median(jit)) if jit.size else float("nan"),
    }
