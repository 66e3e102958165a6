"""The augmented dataset on disk (diffusion_policy ReplayBuffer layout): writer, reader, validation."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np

from opgen_jax.errors import DatasetError
from opgen_jax.io import StoreError, read_replay_buffer, write_replay_buffer

__all__ = ["AugmentedDataset", "save_dataset", "load_dataset", "action_stats"]


@dataclasses.dataclass(frozen=True)
class AugmentedDataset:
    """An augmented dataset held in host memory (numpy).

    Attributes:
      img: (K, H, W, 3) uint8 wrist-camera images.
      action: (K, A, 7) float32 action chunks [t, angle-axis, gripper] in the EEF frame.
      eef_pose: (K, 7) float32 wxyz_xyz.
      cam_pose: (K, 7) float32 wxyz_xyz.
      gripper: (K,) float32 gripper state.
      weight: (K,) float32 non-negative sampling weights (ones if the store has none).
      episode_ends: (E,) int64 cumulative episode ends; the last equals K.
      stats: per action dimension {"min", "max", "mean", "std"}, each a (7,) float32 array.
      attrs: the store's root attributes.
    """

    img: np.ndarray
    action: np.ndarray
    eef_pose: np.ndarray
    cam_pose: np.ndarray
    gripper: np.ndarray
    weight: np.ndarray
    episode_ends: np.ndarray
    stats: dict[str, np.ndarray]
    attrs: dict

    @property
    def num_points(self) -> int:
        return int(self.img.shape[0])

    @property
    def num_episodes(self) -> int:
        return int(self.episode_ends.shape[0])

    def episode_ids(self) -> np.ndarray:
        """(K,) int64 index of the episode each sample belongs to."""
        starts = np.concatenate([[0], self.episode_ends[:-1]])
        return np.repeat(np.arange(self.num_episodes), self.episode_ends - starts)


def action_stats(action: np.ndarray) -> dict[str, np.ndarray]:
    """Per-dimension min / max / mean / std of action chunks.

    Args:
      action: (K, A, D) actions.

    Returns:
      dict of (D,) float32 arrays "min", "max", "mean", "std", over all K*A rows.
    """
    flat = np.asarray(action, dtype=np.float64).reshape(-1, action.shape[-1])
    return {
        "min": flat.min(0).astype(np.float32),
        "max": flat.max(0).astype(np.float32),
        "mean": flat.mean(0).astype(np.float32),
        "std": flat.std(0).astype(np.float32),
    }


# key -> (trailing shape, None meaning "any"; allowed dtype kinds; target dtype; description)
_SPEC: dict[str, tuple[tuple, str, np.dtype, str]] = {
    "img": ((None, None, 3), "u", np.uint8, "(K, H, W, 3) uint8"),
    "action": ((None, 7), "f", np.float32, "(K, A, 7) float32"),
    "eef_pose": ((7,), "f", np.float32, "(K, 7) float32 wxyz_xyz"),
    "cam_pose": ((7,), "f", np.float32, "(K, 7) float32 wxyz_xyz"),
    "gripper": ((), "fiub", np.float32, "(K,) float32"),
    "weight": ((), "fiu", np.float32, "(K,) float32"),
}
_REQUIRED = ("img", "action", "eef_pose", "cam_pose", "gripper")


def _validate(data: dict, episode_ends: np.ndarray, where: str) -> dict[str, np.ndarray]:
    """Checks keys, shapes, dtypes, lengths and finiteness; returns arrays in their target dtypes."""
    for key in _REQUIRED:
        if key not in data:
            raise DatasetError(
                f"{where}: missing key data/{key}, expected {_SPEC[key][3]}; "
                f"present: {sorted(data)}. Re-run the augment stage to rebuild the dataset."
            )
    out = {}
    n = None
    for key, (trailing, kinds, dtype, desc) in _SPEC.items():
        if key not in data:
            continue
        arr = np.asarray(data[key])
        ok_rank = arr.ndim == 1 + len(trailing)
        ok_dims = ok_rank and all(t is None or t == s for t, s in zip(trailing, arr.shape[1:], strict=True))
        if not ok_dims:
            raise DatasetError(f"{where}: data/{key} has shape {arr.shape}, expected {desc}")
        if arr.dtype.kind not in kinds or (dtype == np.uint8 and arr.dtype != np.uint8):
            raise DatasetError(f"{where}: data/{key} has dtype {arr.dtype}, expected {desc}")
        if n is None:
            n = arr.shape[0]
        elif arr.shape[0] != n:
            raise DatasetError(
                f"{where}: data/{key} has {arr.shape[0]} rows but data/img has {n}; "
                f"every data/<key> must have the same first axis K ({desc})"
            )
        arr = arr.astype(dtype, copy=False)
        if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
            bad = int(np.argwhere((~np.isfinite(arr.reshape(arr.shape[0], -1))).any(1))[0, 0])
            raise DatasetError(f"{where}: data/{key} contains NaN/inf (first at row {bad}), expected {desc}")
        out[key] = arr
    if n == 0:
        raise DatasetError(f"{where}: the dataset is empty (K = 0)")
    if "weight" in out:
        w = out["weight"]
        if np.any(w < 0) or not np.any(w > 0):
            raise DatasetError(f"{where}: data/weight must be >= 0 with a positive sum, (K,) float32")
    else:
        out["weight"] = np.ones((n,), np.float32)
    ends = np.asarray(episode_ends)
    if (ends.ndim != 1 or ends.shape[0] == 0 or ends.dtype.kind not in "iu"
            or np.any(np.diff(ends) <= 0) or ends[0] <= 0 or ends[-1] != n):
        raise DatasetError(
            f"{where}: meta/episode_ends = {ends[:8]}... is invalid, expected (E,) int64 strictly "
            f"increasing cumulative ends with the last equal to K = {n}"
        )
    out["episode_ends"] = ends.astype(np.int64)
    return out


def save_dataset(
    path: str | os.PathLike,
    *,
    img: np.ndarray,
    action: np.ndarray,
    eef_pose: np.ndarray,
    cam_pose: np.ndarray,
    gripper: np.ndarray,
    weight: np.ndarray | None = None,
    episode_ends: np.ndarray,
    attrs: dict | None = None,
) -> Path:
    """Validates and writes an augmented dataset (`dataset.zarr`, or `.npz` by suffix), atomically.

    Args:
      path: destination store.
      img: (K, H, W, 3) uint8.
      action: (K, A, 7) float32 action chunks (A = the policy's prediction horizon, 4).
      eef_pose: (K, 7) wxyz_xyz.
      cam_pose: (K, 7) wxyz_xyz.
      gripper: (K,) gripper state.
      weight: (K,) sampling weights, or None for uniform.
      episode_ends: (E,) cumulative episode ends.
      attrs: extra JSON metadata for the root group; `action_stats` and `num_points` are added.

    Returns:
      The path written.

    Raises:
      DatasetError: an array has the wrong shape, dtype or length, or contains NaN.
    """
    data = {"img": img, "action": action, "eef_pose": eef_pose, "cam_pose": cam_pose,
            "gripper": gripper}
    if weight is not None:
        data["weight"] = weight
    arrays = _validate(data, episode_ends, where=f"save_dataset({path})")
    ends = arrays.pop("episode_ends")
    stats = action_stats(arrays["action"])
    all_attrs = dict(attrs or {})
    all_attrs["action_stats"] = {k: v.tolist() for k, v in stats.items()}
    all_attrs["num_points"] = int(arrays["img"].shape[0])
    return write_replay_buffer(path, arrays, ends, all_attrs)


def load_dataset(path: str | os.PathLike) -> AugmentedDataset:
    """Reads and validates an augmented dataset written by `save_dataset` (or in the same layout).

    Action statistics are recomputed from the data (the store's `action_stats` attribute is
    informative only, so a hand-edited store cannot normalise with stale numbers).

    Raises:
      DatasetError: missing path or key, wrong shape or dtype, inconsistent lengths, NaNs.
    """
    path = Path(path)
    if not path.exists():
        raise DatasetError(
            f"dataset not found: {path}; run `opgen augment` first or pass dataset=<path to dataset.zarr>"
        )
    try:
        data, ends, attrs = read_replay_buffer(path)
    except KeyError as e:
        raise DatasetError(f"{path}: missing {e.args[0]} in the ReplayBuffer store") from None
    except StoreError as e:
        raise DatasetError(f"{path}: {e}") from None
    except Exception as e:  # zarr raises several types for a folder that is not a store
        raise DatasetError(f"{path}: not a readable ReplayBuffer store ({type(e).__name__}: {e})") from None
    arrays = _validate(data, ends, where=str(path))
    return AugmentedDataset(
        img=arrays["img"], action=arrays["action"], eef_pose=arrays["eef_pose"],
        cam_pose=arrays["cam_pose"], gripper=arrays["gripper"], weight=arrays["weight"],
        episode_ends=arrays["episode_ends"], stats=action_stats(arrays["action"]), attrs=dict(attrs),
    )
