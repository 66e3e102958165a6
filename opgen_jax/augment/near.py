"""Near the bottleneck: the measured label onset and pose spacing, and optional densification.

A policy that reproduces the dataset's labels exactly commands the skill at the first pose of its
trajectory whose gripper label is 1. With the labels on inside 1 cm (paper §III-D) and poses
spaced uniformly in arc length (a few mm apart at K = 20000), that pose lies between 1 cm minus
one step and 1 cm from the bottleneck: just inside the paper's 1 cm success criterion. These
functions measure where that is in a dataset (`near_facts`, written to `dataset/summary.json`)
and, as a default-off option, put more poses there (`densify_near`, docs/stops.md).

The room the paper leaves (§III-D, "Rendering and Action Assignment"): "The gripper state is
assigned a value of 1 (close) only when the pose is within 1 cm of the bottleneck. Since fewer
than 1% of augmented poses are near the bottleneck, we oversample poses within 1 cm of it to
ensure balanced data distribution." "Only when" is a necessary condition: labels that turn on
inside a smaller radius (`augment.close_radius`) keep it. How the poses near the bottleneck are
oversampled is not said: re-weighting the poses there (`augment.oversample_fraction`, the
default) or sampling more poses there (`augment.densify_radius`) both do it. And §IV names the
failure this addresses: "nearly all failure cases stemmed from last-inch inaccuracies—either due
to premature gripper command or collisions ... as well as a limited number of grasp action labels".
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import jaxlie
import numpy as np

from opgen_jax.geometry import slerp

__all__ = ["bottleneck_distance", "near_facts", "densify_near", "SPACING_RADIUS_M"]

SPACING_RADIUS_M = 0.03  # the pose spacing is measured within this distance of the bottleneck


def bottleneck_distance(eef_poses: np.ndarray, bottleneck: np.ndarray) -> np.ndarray:
    """`(K,)` EEF position to bottleneck position, m (the distance `gripper_labels` thresholds)."""
    return np.linalg.norm(np.asarray(eef_poses)[:, 4:7] - np.asarray(bottleneck)[None, 4:7], axis=-1)


def _stats(x: np.ndarray, scale: float) -> dict:
    if x.size == 0:
        return {"median": None, "min": None, "max": None}
    return {"median": float(np.median(x) * scale), "min": float(x.min() * scale), "max": float(x.max() * scale)}


def near_facts(eef_poses: np.ndarray, episode_ends: np.ndarray, bottleneck: np.ndarray, gripper: np.ndarray,
               spacing_radius: float = SPACING_RADIUS_M) -> dict:
    """Where each trajectory's gripper label first turns on, and how far apart its poses are near the end.

    Args:
      eef_poses: `(K, 7)` wxyz_xyz, episodes concatenated.
      episode_ends: `(E,)` cumulative ends.
      bottleneck: `(7,)` bottleneck pose.
      gripper: `(K,)` gripper labels (> 0.5: close).
      spacing_radius: steps between consecutive poses of one episode, both within this distance
        (m) of the bottleneck, make the spacing statistics.

    Returns:
      JSON-ready `{label_onset_m: {median, min, max, episodes, never}, near_spacing_mm: {radius_m,
      median, min, max, steps}}`: `label_onset_m` are the distances (m) of the first label-1 pose
      of each episode, over the `episodes` that have one (`never`: the episodes without);
      `near_spacing_mm` the step lengths (mm) of the `steps` steps near the bottleneck. None where
      there is nothing to measure.
    """
    ends = np.asarray(episode_ends, np.int64)
    d = bottleneck_distance(eef_poses, bottleneck)
    on = np.asarray(gripper) > 0.5
    starts = np.concatenate([[0], ends[:-1]])
    onset = []
    for s, e in zip(starts, ends, strict=True):
        hit = np.flatnonzero(on[s:e])
        if hit.size:
            onset.append(d[s + hit[0]])
    p = np.asarray(eef_poses, np.float64)[:, 4:7]
    step = np.linalg.norm(np.diff(p, axis=0), axis=1)
    same = np.ones(len(step), bool)
    same[ends[:-1] - 1] = False  # the step from an episode's last pose to the next episode's first
    near = same & (d[:-1] < spacing_radius) & (d[1:] < spacing_radius)
    return {
        "label_onset_m": {**_stats(np.asarray(onset, np.float64), 1.0), "episodes": len(onset),
                          "never": int(len(ends) - len(onset))},
        "near_spacing_mm": {"radius_m": float(spacing_radius), **_stats(step[near], 1000.0),
                            "steps": int(near.sum())},
    }


def densify_near(eef_poses: np.ndarray, episode_ends: np.ndarray, bottleneck: np.ndarray, radius: float,
                 step: float) -> tuple[np.ndarray, np.ndarray]:
    """Subdivides each trajectory's steps near the bottleneck so that none is longer than `step`.

    A step `E_i -> E_{i+1}` of one episode with either end within `radius` (m) of the bottleneck
    and longer than `step` (m) gets `ceil(length / step) - 1` poses between its ends, interpolated
    as the ATG's final stage interpolates (SLERP on the rotation, linear in position; paper
    §III-C). The given poses are kept verbatim and in order; each episode still ends where it did.

    Args:
      eef_poses: `(K, 7)` wxyz_xyz, episodes concatenated.
      episode_ends: `(E,)` cumulative ends.
      bottleneck: `(7,)` bottleneck pose.
      radius: 0 (or less) returns the inputs unchanged.
      step: the longest step left near the bottleneck, m (> 0).

    Returns:
      `(K', 7)` float64 poses and `(E,)` int64 cumulative ends, `K' >= K`.
    """
    poses = np.asarray(eef_poses, np.float64)
    ends = np.asarray(episode_ends, np.int64)
    if radius <= 0:
        return poses, ends
    if not step > 0:
        raise ValueError(f"densify_near: step must be > 0 m, got {step!r}")
    K = len(poses)
    d = bottleneck_distance(poses, bottleneck)
    length = np.zeros(K)
    length[:-1] = np.linalg.norm(np.diff(poses[:, 4:7], axis=0), axis=1)
    inner = np.zeros(K, bool)
    inner[:-1] = np.minimum(d[:-1], d[1:]) < radius
    inner[ends - 1] = False  # an episode's last pose has no next pose of its own
    # the small slack keeps a step of exactly n * step from getting one pose too many
    m = np.where(inner, np.maximum(np.ceil(length / step - 1e-9).astype(np.int64) - 1, 0), 0)
    src = np.repeat(np.arange(K), 1 + m)  # each output row's source step
    k = np.arange(len(src)) - np.repeat(np.cumsum(1 + m) - (1 + m), 1 + m)  # 0 = the given pose
    out = poses[src].copy()
    new = k > 0
    if new.any():
        i = src[new]
        t = k[new] / (m[i] + 1.0)
        with jax.enable_x64(True):  # interpolate in float64, as label_actions differentiates
            T0 = jaxlie.SE3(jnp.asarray(poses[i]))
            T1 = jaxlie.SE3(jnp.asarray(poses[i + 1]))
            out[new] = np.asarray(slerp(T0, T1, jnp.asarray(t)).wxyz_xyz)
    return out, np.cumsum(1 + m)[ends - 1]
