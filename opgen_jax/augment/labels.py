"""Action labels and sampling weights for trajectories that end at the bottleneck."""

from __future__ import annotations

import numpy as np

from opgen_jax.demo.demo import label_actions

__all__ = ["action_chunks", "gripper_labels", "oversampling_weights"]


def gripper_labels(eef_poses: np.ndarray, bottleneck: np.ndarray, radius: float = 0.01) -> np.ndarray:
    """`(K,)` 1.0 where the EEF lies within `radius` of the bottleneck position (docs/architecture.md §1)."""
    d = np.linalg.norm(np.asarray(eef_poses)[:, 4:7] - np.asarray(bottleneck)[None, 4:7], axis=-1)
    return (d < radius).astype(np.float32)


def action_chunks(eef_poses: np.ndarray, episode_ends: np.ndarray, gripper: np.ndarray, horizon: int) -> np.ndarray:
    """Per sample, the next `horizon` actions `[pose6(E_j^-1 E_{j+1}), g_j]` of its own episode.

    Past an episode's end the chunk repeats its last action with zero motion (the EEF rests at the
    bottleneck, commanding the skill), as diffusion_policy pads sequences at their ends.

    Args:
      eef_poses: `(K, 7)` wxyz_xyz, episodes concatenated.
      episode_ends: `(E,)` cumulative ends.
      gripper: `(K,)` gripper labels g_j.
      horizon: actions per chunk.

    Returns:
      `(K, horizon, 7)` float32.
    """
    ends = np.asarray(episode_ends, np.int64)
    a = label_actions(eef_poses, gripper)  # row j: E_j -> E_{j+1}, across episode joins too
    a[ends - 1, :6] = 0.0  # an episode's last pose has no next pose of its own
    K = len(eef_poses)
    episode_last = np.repeat(ends - 1, np.diff(np.concatenate([[0], ends])))  # (K,)
    idx = np.minimum(np.arange(K)[:, None] + np.arange(horizon)[None], episode_last[:, None])
    return a[idx].astype(np.float32)


def oversampling_weights(near: np.ndarray, fraction: float) -> np.ndarray:
    """Sampling weights (mean 1) giving the `near` samples `fraction` of the total mass.

    Uniform when `fraction` is 0, or when every sample, or none, is near.
    """
    near = np.asarray(near, bool)
    n, n_near = near.size, int(near.sum())
    if fraction <= 0 or n_near == 0 or n_near == n:
        return np.ones(n, np.float32)
    w = np.where(near, fraction / n_near, (1.0 - fraction) / (n - n_near))
    return (w * n).astype(np.float32)
