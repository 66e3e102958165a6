"""Checks of a zarr v2 store's chunk files before any is decoded: present, and as long as they say.

zarr reads a missing chunk file as the array's fill value (zeros: a deleted image chunk becomes
black frames, a deleted action chunk zero actions), and blosc decodes a truncated chunk past its
end (a segfault, exit 139, no message). Each chunk file is checked against the array's shape
(every chunk of the grid present, where the writer promised to write them all) and against its
own header before zarr touches it: a blosc chunk's 16-byte header holds its compressed length
(`cbytes`, the file's length) and its decoded length (`nbytes`, the chunk's bytes); an
uncompressed chunk must hold exactly the chunk's bytes. Other codecs are left to the guarded
decode of the caller (they raise instead of crashing).
"""

from __future__ import annotations

import itertools
import json
import math
import os
import struct
from pathlib import Path

import numpy as np

__all__ = ["StoreError", "check_zarr_store", "check_episode_ends", "ALL_CHUNKS_ATTR"]

# set on each array by `opgen_jax.io.write_replay_buffer` (which writes every chunk, the all-fill
# ones included); an older store without it may lack all-zero chunks legitimately
ALL_CHUNKS_ATTR = "all_chunks_written"
_BLOSC_HEADER = 16


class StoreError(ValueError):
    """A damaged store: a missing or truncated chunk, or episode ends that do not fit the arrays."""


def _array_dirs(root: Path):
    for meta in sorted(root.rglob(".zarray")):
        yield meta.parent


def _check_array(adir: Path, root: Path) -> None:
    name = adir.relative_to(root).as_posix()
    try:
        meta = json.loads((adir / ".zarray").read_text())
        attrs = json.loads((adir / ".zattrs").read_text()) if (adir / ".zattrs").exists() else {}
    except (OSError, ValueError) as e:
        raise StoreError(f"{name}/.zarray is damaged ({type(e).__name__}: {e})") from None
    shape, chunks = [int(s) for s in meta["shape"]], [int(c) for c in meta["chunks"]]
    sep = meta.get("dimension_separator") or "."
    itemsize = np.dtype(meta["dtype"]).itemsize if isinstance(meta["dtype"], str) else None
    expected = math.prod(chunks) * itemsize if itemsize else None
    compressor, filters = meta.get("compressor"), meta.get("filters")
    strict = bool(attrs.get(ALL_CHUNKS_ATTR))
    grid = [math.ceil(s / c) if c else 0 for s, c in zip(shape, chunks, strict=True)]
    indices = itertools.product(*[range(g) for g in grid]) if shape else [()]
    n_chunks = math.prod(grid) if shape else 1
    for idx in indices:
        key = sep.join(str(i) for i in idx) if idx else "0"
        f = adir / key
        if not f.is_file():
            if strict:
                raise StoreError(f"{name}: chunk file '{key}' is missing ({n_chunks} expected for shape {shape}, "
                                 f"chunks {chunks}): the store is incomplete (a deleted or uncopied file); it "
                                 "would read as zeros")
            continue
        size = f.stat().st_size
        if compressor is None and not filters:
            if expected is not None and size != expected:
                raise StoreError(f"{name}/{key}: {size} bytes, an uncompressed chunk holds {expected} (truncated)")
        elif compressor is not None and compressor.get("id") == "blosc":
            with open(f, "rb") as fh:
                head = fh.read(_BLOSC_HEADER)
            if len(head) < _BLOSC_HEADER:
                raise StoreError(f"{name}/{key}: {size} bytes, shorter than a blosc header (truncated)")
            nbytes, _blocksize, cbytes = struct.unpack("<III", head[4:16])
            if cbytes != size:
                raise StoreError(f"{name}/{key}: {size} bytes, its blosc header says {cbytes} (truncated or "
                                 "damaged)")
            if not filters and expected is not None and nbytes != expected:
                raise StoreError(f"{name}/{key}: decodes to {nbytes} bytes, a chunk of {chunks} {meta['dtype']} "
                                 f"holds {expected} (damaged)")


def check_zarr_store(path: str | os.PathLike) -> None:
    """Raises StoreError naming the first missing or damaged chunk of a zarr v2 store.

    Stores of another format (zarr v3's `zarr.json`) pass unchecked: the caller decodes them
    under a guard.
    """
    root = Path(path)
    for adir in _array_dirs(root):
        _check_array(adir, root)


def check_episode_ends(ends: np.ndarray, data: dict[str, np.ndarray]) -> None:
    """Episode ends must be positive, strictly increasing, and end exactly at the arrays' length.

    Raises:
      StoreError: naming the ends, the arrays' lengths, and the array that disagrees.
    """
    ends = np.asarray(ends)
    lengths = {k: int(np.shape(v)[0]) for k, v in data.items() if np.ndim(v) > 0}
    if len(set(lengths.values())) > 1:
        raise StoreError(f"the data arrays differ in length ({', '.join(f'data/{k}: {n}' for k, n in lengths.items())})"
                         "; every array needs one row per step")
    n = next(iter(lengths.values()), None)
    shown = ends[:6].tolist()
    if ends.ndim != 1 or ends.size == 0 or ends.dtype.kind not in "iu":
        raise StoreError(f"meta/episode_ends = {shown} must be a non-empty 1-D integer array")
    if ends[0] <= 0 or np.any(np.diff(ends) <= 0):
        raise StoreError(f"meta/episode_ends = {shown}... must be positive and strictly increasing (cumulative ends)")
    if n is not None and int(ends[-1]) != n:
        raise StoreError(f"meta/episode_ends ends at {int(ends[-1])} but the data arrays hold {n} steps; the last "
                         "end must equal the number of steps")
