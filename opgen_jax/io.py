"""Atomic file writing and the diffusion_policy ReplayBuffer layout in zarr (and .npz).

A ReplayBuffer store holds `data/<key>` arrays concatenated over episodes along axis 0, and
`meta/episode_ends` (int64, cumulative end index of each episode), in zarr format 2 so that
diffusion_policy's `ReplayBuffer.copy_from_path` reads it unchanged. Metadata (intrinsics, the
camera calibration, ...) goes into the root group's attributes as JSON.

Everything is written to a temporary sibling and renamed into place when complete, so a killed
process never leaves a half-written store that looks whole.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import uuid
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np

from opgen_jax.zarr_check import ALL_CHUNKS_ATTR, StoreError, check_zarr_store

__all__ = [
    "atomic_path",
    "write_json",
    "write_replay_buffer",
    "read_replay_buffer",
    "StoreError",
]


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yields a temporary sibling of `path`; on success renames it onto `path` (file or folder).

    On an exception the temporary is removed and `path` is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{uuid.uuid4().hex[:8]}")
    try:
        yield tmp
        if path.is_dir() and not path.is_symlink():
            old = path.with_name(f".{path.name}.old-{uuid.uuid4().hex[:8]}")
            os.replace(path, old)
            os.replace(tmp, path)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, path)
    finally:
        if tmp.is_dir():
            shutil.rmtree(tmp, ignore_errors=True)
        elif tmp.exists():
            tmp.unlink()


def write_json(obj, path: str | os.PathLike) -> None:
    """Writes `obj` as indented JSON, atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=False, default=_json_default) + "\n")


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _chunks(shape: tuple[int, ...], itemsize: int, target_bytes: int = 4 << 20) -> tuple[int, ...]:
    per_row = max(1, int(np.prod(shape[1:], dtype=np.int64)) * itemsize)
    rows = int(max(1, min(shape[0] if shape else 1, target_bytes // per_row)))
    return (rows, *shape[1:]) if shape else ()


def write_replay_buffer(
    path: str | os.PathLike,
    data: Mapping[str, np.ndarray],
    episode_ends: np.ndarray,
    attrs: Mapping | None = None,
) -> Path:
    """Writes a ReplayBuffer store (`.zarr` folder, or `.npz` file by the path's suffix).

    Args:
      path: destination; `*.npz` writes one compressed npz with keys `data/<key>`,
        `meta/episode_ends` and `attrs` (JSON string); anything else a zarr v2 folder.
      data: arrays with a common first axis (the total number of steps).
      episode_ends: `(E,)` cumulative ends; the last equals the number of steps.
      attrs: JSON-serialisable metadata stored on the root group.

    Returns:
      The path written.
    """
    path = Path(path)
    episode_ends = np.asarray(episode_ends, dtype=np.int64)
    attrs = json.loads(json.dumps(dict(attrs or {}), default=_json_default))
    if path.suffix == ".npz":
        with atomic_path(path) as tmp:
            arrays = {f"data/{k}": np.asarray(v) for k, v in data.items()}
            arrays["meta/episode_ends"] = episode_ends
            arrays["attrs"] = np.array(json.dumps(attrs))
            with open(tmp, "wb") as f:
                np.savez_compressed(f, **arrays)
        return path

    import zarr

    with atomic_path(path) as tmp:
        root = zarr.open_group(str(tmp), mode="w", zarr_format=2)
        g_data = root.require_group("data")
        for key, value in data.items():
            value = np.ascontiguousarray(value)
            # every chunk written, the all-zero ones too (zarr skips those by default), so that a
            # missing chunk file means damage and is refused on reading (opgen_jax/zarr_check.py)
            arr = g_data.create_array(
                key, shape=value.shape, dtype=value.dtype,
                chunks=_chunks(value.shape, value.dtype.itemsize),
                config={"write_empty_chunks": True}, attributes={ALL_CHUNKS_ATTR: True},
            )
            arr[...] = value
        g_meta = root.require_group("meta")
        ends = g_meta.create_array("episode_ends", shape=episode_ends.shape, dtype=np.int64,
                                   chunks=(max(1, episode_ends.shape[0]),), config={"write_empty_chunks": True},
                                   attributes={ALL_CHUNKS_ATTR: True})
        ends[...] = episode_ends
        root.attrs.update(attrs)
    return path


def read_replay_buffer(path: str | os.PathLike) -> tuple[dict[str, np.ndarray], np.ndarray, dict]:
    """Reads a ReplayBuffer store written by `write_replay_buffer` or diffusion_policy.

    Returns:
      (data dict of numpy arrays, episode_ends (E,) int64, attrs dict).

    Raises:
      FileNotFoundError: no such path.
      StoreError: a missing or truncated chunk file (`opgen_jax.zarr_check`). Other structural problems are left to the caller's
      validation (which knows which keys it needs), except a store without `meta/episode_ends`
      or `data`, which raises KeyError naming it.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(str(path))
    if path.suffix == ".npz":
        with np.load(path, allow_pickle=False) as z:
            data = {k[len("data/"):]: z[k] for k in z.files if k.startswith("data/")}
            if "meta/episode_ends" not in z.files:
                raise KeyError("meta/episode_ends")
            ends = np.asarray(z["meta/episode_ends"], dtype=np.int64)
            attrs = json.loads(str(z["attrs"])) if "attrs" in z.files else {}
        return data, ends, attrs

    import zarr

    check_zarr_store(path)  # StoreError for a missing or truncated chunk, before blosc decodes it
    root = zarr.open_group(str(path), mode="r")
    keys = set(root.group_keys())
    if "data" not in keys:
        raise KeyError("data")
    if "meta" not in keys or "episode_ends" not in set(root["meta"].array_keys()):
        raise KeyError("meta/episode_ends")
    g_data = root["data"]
    data = {k: np.asarray(g_data[k][...]) for k in g_data.array_keys()}
    ends = np.asarray(root["meta"]["episode_ends"][...], dtype=np.int64)
    return data, ends, dict(root.attrs)
