"""The augmentation stage: camera poses, batched rendering, labels, oversampling -> dataset.zarr."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import jax.numpy as jnp
import numpy as np
from tqdm.auto import tqdm

from opgen_jax.augment.config import AugmentConfig
from opgen_jax.augment.dataset import save_dataset
from opgen_jax.augment.labels import action_chunks, gripper_labels, oversampling_weights
from opgen_jax.augment.near import bottleneck_distance, densify_near, near_facts
from opgen_jax.geometry import Cameras, Intrinsics, as_se3

__all__ = ["RenderFn", "camera_poses", "render_in_batches", "label_trajectories", "build_dataset"]

RenderFn = Callable[[Cameras], np.ndarray]
"""`render_fn(cameras) -> (N, H, W, 3) uint8` images of the segmented object."""


def camera_poses(eef_poses: np.ndarray, T_eef_cam: np.ndarray) -> np.ndarray:
    """`(K, 7)` camera poses `T_world_cam = T_world_eef @ T_eef_cam` (paper: C_i^aug)."""
    T = as_se3(jnp.asarray(eef_poses, jnp.float32)) @ as_se3(jnp.asarray(T_eef_cam, jnp.float32))
    return np.asarray(T.wxyz_xyz)


def render_in_batches(render_fn: RenderFn, cam_poses: np.ndarray, intrinsics: Intrinsics, batch: int,
                      *, progress: bool = True, desc: str = "render") -> np.ndarray:
    """Renders `(K, 7)` camera poses in batches of `batch`; `(K, H, W, 3)` uint8."""
    K = len(cam_poses)
    out = np.empty((K, intrinsics.height, intrinsics.width, 3), np.uint8)
    with tqdm(total=K, desc=desc, unit="img", disable=not progress, leave=False) as bar:
        for s in range(0, K, batch):
            e = min(K, s + batch)
            out[s:e] = np.asarray(render_fn(Cameras(poses=jnp.asarray(cam_poses[s:e]), intrinsics=intrinsics)))
            bar.update(e - s)
    return out


def label_trajectories(eef_poses: np.ndarray, episode_ends: np.ndarray, bottleneck: np.ndarray, cfg: AugmentConfig,
                       *, densify: bool = True) -> dict:
    """The dataset's poses and labels from trajectories, without images: what `build_dataset` stores
    besides the images and camera poses (and what a label diagnostic replays).

    Args:
      eef_poses: `(K, 7)` EEF poses, episodes concatenated, each ending at the bottleneck.
      episode_ends: `(E,)` cumulative ends.
      bottleneck: `(7,)` bottleneck EEF pose.
      cfg: labelling and oversampling options (`close_radius`, `densify_radius`, ...).
      densify: apply `cfg.densify_radius` (False where the images are given, e.g. the demo's frames).

    Returns:
      `{eef_pose (K', 7) float64, episode_ends (E,), gripper (K',), action (K', horizon, 7),
      weight (K',), near (K',) bool, densified: poses added (int)}`.
    """
    eef_poses = np.asarray(eef_poses, np.float64)
    episode_ends = np.asarray(episode_ends, np.int64)
    k0 = len(eef_poses)
    if densify and cfg.densify_radius > 0:
        eef_poses, episode_ends = densify_near(eef_poses, episode_ends, bottleneck, cfg.densify_radius,
                                               cfg.densify_step)
    if cfg.close_radius is None:  # the paper's rule: "close" and "oversampled" are the same poses
        g = gripper_labels(eef_poses, bottleneck, cfg.gripper_radius)
        near = g > 0.5
    else:
        g = gripper_labels(eef_poses, bottleneck, cfg.close_radius)
        near = bottleneck_distance(eef_poses, bottleneck) < cfg.gripper_radius
    return {"eef_pose": eef_poses, "episode_ends": episode_ends, "gripper": g,
            "action": action_chunks(eef_poses, episode_ends, g, cfg.horizon),
            "weight": oversampling_weights(near, cfg.oversample_fraction), "near": near,
            "densified": int(len(eef_poses) - k0)}


def build_dataset(
    out_path: str | os.PathLike,
    eef_poses: np.ndarray,
    episode_ends: np.ndarray,
    *,
    bottleneck: np.ndarray,
    T_eef_cam: np.ndarray,
    intrinsics: Intrinsics,
    render_fn: RenderFn | None,
    cfg: AugmentConfig,
    images: np.ndarray | None = None,
    attrs: dict | None = None,
    progress: bool = True,
) -> dict:
    """Renders and labels trajectories into a diffusion_policy-layout dataset (docs/architecture.md §2).

    Args:
      out_path: the `dataset.zarr` to write (atomically).
      eef_poses: `(K, 7)` EEF poses, episodes concatenated, each ending at the bottleneck.
      episode_ends: `(E,)` cumulative ends.
      bottleneck: `(7,)` bottleneck EEF pose.
      T_eef_cam: `(7,)` camera calibration.
      intrinsics: camera intrinsics of the rendered images.
      render_fn: renders segmented images at camera poses; unused when `images` is given.
      cfg: labelling and oversampling options.
      images: `(K, H, W, 3)` images already at hand (the demo's own frames for `no_aug`).
      attrs: extra metadata for the store.

    Returns:
      Summary: num_points, num_episodes, near_fraction (before oversampling), near_mass (after),
      and where the labels turn on (`augment.near.near_facts`: label_onset_m, near_spacing_mm);
      with `cfg.densify_radius` > 0 also `densified` (poses added, or why none were).
    """
    lab = label_trajectories(eef_poses, episode_ends, bottleneck, cfg, densify=images is None)
    eef_poses, episode_ends, g, chunks, w, near = (lab[k] for k in ("eef_pose", "episode_ends", "gripper", "action",
                                                                    "weight", "near"))
    extra: dict = {}
    if cfg.densify_radius > 0:
        extra["densified"] = lab["densified"] if images is None else \
            "not applied: the images were given (the demonstration's own frames)"
    cam = camera_poses(eef_poses, T_eef_cam)
    if images is None:
        if render_fn is None:
            raise ValueError("build_dataset needs render_fn or images")
        images = render_in_batches(render_fn, cam, intrinsics, cfg.render_batch, progress=progress)
    meta = {
        "num_points": int(len(eef_poses)),
        "horizon": int(cfg.horizon),
        "gripper_radius": float(cfg.gripper_radius),
        "oversample_fraction": float(cfg.oversample_fraction),
        "intrinsics": intrinsics.to_dict(),
        "T_eef_cam": np.asarray(T_eef_cam, np.float64).tolist(),
        "bottleneck": np.asarray(bottleneck, np.float64).tolist(),
        **(attrs or {}),
    }
    # the options' keys only where they are on: a default store stays byte-identical to before them
    if cfg.close_radius is not None:
        meta["close_radius"] = float(cfg.close_radius)
    if isinstance(extra.get("densified"), int):
        meta["densify_radius"], meta["densify_step"] = float(cfg.densify_radius), float(cfg.densify_step)
    save_dataset(
        Path(out_path), img=np.asarray(images, np.uint8), action=chunks,
        eef_pose=eef_poses.astype(np.float32), cam_pose=cam.astype(np.float32), gripper=g,
        weight=w, episode_ends=episode_ends, attrs=meta,
    )
    return {
        "num_points": int(len(eef_poses)),
        "num_episodes": int(len(episode_ends)),
        "near_fraction": float(near.mean()),
        "near_mass": float((w * near).sum() / w.sum()),
        **near_facts(eef_poses, episode_ends, bottleneck, g),
        **extra,
    }
