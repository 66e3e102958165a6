"""Loading, validating and saving demonstrations (zarr in diffusion_policy's layout, or .npz)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from opgen_jax.demo.demo import Demo, segment_bottleneck
from opgen_jax.errors import DemoError
from opgen_jax.geometry import Intrinsics
from opgen_jax.io import read_replay_buffer, write_replay_buffer
from opgen_jax.zarr_check import StoreError, check_episode_ends

__all__ = ["load_demo", "save_demo", "validate_demo_arrays", "REQUIRED_KEYS", "REQUIRED_ATTRS"]

REQUIRED_KEYS = ("img", "mask", "eef_pose", "cam_pose", "action", "gripper")
REQUIRED_ATTRS = ("intrinsics", "T_eef_cam", "object_center", "bottleneck_threshold")
_QUAT_TOL = 1e-3
_FIX = (
    "A demo store needs data/img (T,H,W,3) uint8, data/mask (T,H,W) bool, data/eef_pose and "
    "data/cam_pose (T,7) wxyz_xyz, data/action (T,7), data/gripper (T,), optional data/depth "
    "(T,H,W) float32, meta/episode_ends, and attrs intrinsics/T_eef_cam/object_center/"
    "bottleneck_threshold; see README 'Bring your own demonstration'."
)


def save_demo(demo: Demo, path: str | os.PathLike) -> Path:
    """Writes `demo` to `path` (a `.zarr` folder or a `.npz` file), atomically."""
    data = {
        "img": np.asarray(demo.images, np.uint8),
        "mask": np.asarray(demo.masks, bool),
        "eef_pose": np.asarray(demo.eef_poses, np.float32),
        "cam_pose": np.asarray(demo.cam_poses, np.float32),
        "action": np.asarray(demo.actions, np.float32),
        "gripper": np.asarray(demo.gripper, np.float32),
    }
    if demo.depth is not None:
        data["depth"] = np.asarray(demo.depth, np.float32)
    attrs = {
        "intrinsics": demo.intrinsics.to_dict(),
        "T_eef_cam": np.asarray(demo.T_eef_cam, np.float64).tolist(),
        "object_center": np.asarray(demo.object_center, np.float64).tolist(),
        "bottleneck_index": int(demo.bottleneck_index),
        "bottleneck_threshold": float(demo.bottleneck_threshold),
        "fps": float(demo.fps),
        "task": demo.task,
        "format": "opgen_jax.demo/1",
    }
    return write_replay_buffer(path, data, np.array([demo.num_frames]), attrs)


def load_demo(path: str | os.PathLike) -> Demo:
    """Reads and validates a demonstration; any problem raises `DemoError` naming the field.

    The bottleneck is re-derived from the poses (first frame within `bottleneck_threshold` of the
    object centre) when the store does not give `bottleneck_index`, so a user's own demo needs no
    segmentation of its own. A store with several episodes uses the first.
    """
    path = Path(path)
    if not path.exists():
        raise DemoError(f"demo not found: {path} (expected a .zarr folder or .npz file; "
                        "make one with `opgen demo task=mug run_dir=<dir>`)")
    try:
        data, ends, attrs = read_replay_buffer(path)
        check_episode_ends(ends, data)
    except KeyError as e:
        raise DemoError(f"{path}: missing '{e.args[0]}'. {_FIX}") from None
    except StoreError as e:
        raise DemoError(f"{path}: {e}") from None
    except Exception as e:  # noqa: BLE001 - any unreadable store is the user's file problem
        raise DemoError(f"{path}: not a readable demo store ({type(e).__name__}: {e}). {_FIX}") from None
    if ends.size == 0:
        raise DemoError(f"{path}: meta/episode_ends is empty; the store holds no episode.")
    first = int(ends[0])
    data = {k: v[:first] for k, v in data.items()}
    return validate_demo_arrays(data, attrs, source=str(path))


def _attr(attrs: dict, key: str, source: str):
    if key not in attrs:
        raise DemoError(f"{source}: missing attribute '{key}'. {_FIX}")
    return attrs[key]


def validate_demo_arrays(data: dict, attrs: dict, source: str = "demo") -> Demo:
    """Checks every field of a demo given as ReplayBuffer arrays + attrs and builds the `Demo`."""
    for key in REQUIRED_KEYS:
        if key not in data:
            raise DemoError(f"{source}: missing key 'data/{key}'. {_FIX}")
    img = data["img"]
    if img.ndim != 4 or img.shape[-1] != 3:
        raise DemoError(f"{source}: data/img has shape {img.shape}, expected (T, H, W, 3).")
    if img.dtype != np.uint8:
        raise DemoError(f"{source}: data/img has dtype {img.dtype}, expected uint8 (0..255).")
    T, H, W = img.shape[:3]
    if T < 2:
        raise DemoError(f"{source}: the demo has {T} frame(s); at least 2 are needed.")
    expect = {
        "mask": ((T, H, W), (np.bool_,)),
        "eef_pose": ((T, 7), (np.float32, np.float64)),
        "cam_pose": ((T, 7), (np.float32, np.float64)),
        "action": ((T, 7), (np.float32, np.float64)),
        "gripper": ((T,), (np.float32, np.float64)),
        "depth": ((T, H, W), (np.float32, np.float64)),
    }
    for key, (shape, dtypes) in expect.items():
        if key not in data:
            continue
        arr = data[key]
        if tuple(arr.shape) != shape:
            raise DemoError(f"{source}: data/{key} has shape {tuple(arr.shape)}, expected {shape} "
                            f"(T={T} frames of {H}x{W}).")
        if arr.dtype.type not in dtypes:
            names = " or ".join(np.dtype(d).name for d in dtypes)
            raise DemoError(f"{source}: data/{key} has dtype {arr.dtype}, expected {names}.")
    for key in ("eef_pose", "cam_pose", "action", "gripper", "depth"):
        if key in data and not np.all(np.isfinite(data[key])):
            bad = np.argwhere(~np.isfinite(np.asarray(data[key]).reshape(T, -1)))[0, 0]
            raise DemoError(f"{source}: data/{key} has NaN or infinite values (first at frame {bad}).")
    for key in ("eef_pose", "cam_pose"):
        qn = np.linalg.norm(data[key][:, :4], axis=-1)
        bad = np.nonzero(np.abs(qn - 1.0) > _QUAT_TOL)[0]
        if bad.size:
            raise DemoError(f"{source}: data/{key} frame {bad[0]} has a quaternion of norm "
                            f"{qn[bad[0]]:.4f}; poses must be wxyz_xyz with unit quaternions.")

    intr = _attr(attrs, "intrinsics", source)
    try:
        intrinsics = Intrinsics.from_dict(intr)
    except (KeyError, TypeError, ValueError):
        raise DemoError(f"{source}: attribute 'intrinsics' must be a dict with fx, fy, cx, cy, "
                        f"width, height; got {intr!r}.") from None
    if (intrinsics.width, intrinsics.height) != (W, H):
        raise DemoError(f"{source}: intrinsics are {intrinsics.width}x{intrinsics.height} but the "
                        f"images are {W}x{H}.")
    T_eef_cam = np.asarray(_attr(attrs, "T_eef_cam", source), np.float64)
    if T_eef_cam.shape != (7,) or not np.all(np.isfinite(T_eef_cam)):
        raise DemoError(f"{source}: attribute 'T_eef_cam' must be 7 finite numbers (wxyz_xyz).")
    if abs(np.linalg.norm(T_eef_cam[:4]) - 1.0) > _QUAT_TOL:
        raise DemoError(f"{source}: attribute 'T_eef_cam' has a non-unit quaternion.")
    center = np.asarray(_attr(attrs, "object_center", source), np.float64)
    if center.shape != (3,) or not np.all(np.isfinite(center)):
        raise DemoError(f"{source}: attribute 'object_center' must be 3 finite numbers.")
    threshold = float(_attr(attrs, "bottleneck_threshold", source))
    if not threshold > 0:
        raise DemoError(f"{source}: attribute 'bottleneck_threshold' must be > 0 metres.")
    index = segment_bottleneck(data["eef_pose"], center, threshold)
    if index < 0:
        d = np.linalg.norm(data["eef_pose"][:, 4:7] - center, axis=-1).min()
        raise DemoError(f"{source}: no frame lies within the bottleneck threshold of "
                        f"{threshold:.3f} m of the object centre (closest: {d:.3f} m); raise "
                        "'bottleneck_threshold' or check 'object_center'.")
    index = int(attrs.get("bottleneck_index", index))
    if not 0 <= index < T:
        raise DemoError(f"{source}: attribute 'bottleneck_index' = {index} is outside 0..{T - 1}.")
    return Demo(
        images=np.asarray(img),
        masks=np.asarray(data["mask"]),
        depth=np.asarray(data["depth"], np.float32) if "depth" in data else None,
        eef_poses=np.asarray(data["eef_pose"], np.float32),
        cam_poses=np.asarray(data["cam_pose"], np.float32),
        actions=np.asarray(data["action"], np.float32),
        gripper=np.asarray(data["gripper"], np.float32),
        intrinsics=intrinsics,
        T_eef_cam=T_eef_cam,
        object_center=center,
        bottleneck_index=index,
        bottleneck_threshold=threshold,
        fps=float(attrs.get("fps", 20.0)),
        task=str(attrs.get("task", "")),
    )
