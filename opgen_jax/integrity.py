"""Sizes and checksums of a stage's outputs, kept in its stage record, so damage reruns the stage.

`record_outputs` lists every file under a finished stage's outputs with its size and, below
`CRC_MAX_BYTES`, its CRC-32 (zlib: ~1 GB/s, no dependency); `verify_outputs` compares the files
on disk with that list. A truncated, emptied, deleted or rewritten file then fails the stage's
cache check (`RunDir.is_done`), the stage runs again and rewrites it, instead of a later stage
crashing on it (BadZipFile, JSONDecodeError) or reading zeros. Files above the limit are checked
by size alone, which catches truncation, the usual damage of a killed copy or a full disk.

Stage records written before this module have no file list; their outputs are checked for
being readable instead (JSON parses, an npz is a whole zip).
"""

from __future__ import annotations

import json
import os
import sys
import zipfile
import zlib
from collections.abc import Sequence
from pathlib import Path

from opgen_jax.errors import OpgenError

__all__ = ["record_outputs", "verify_outputs", "read_json_file", "RunFolderError", "CRC_MAX_BYTES"]

CRC_MAX_BYTES = 64 << 20
# (path, size, mtime_ns) of files whose CRC matched this process: `is_done` runs many times per
# command (every stage asks for the demo), and an unchanged file needs no second read.
_VERIFIED: set[tuple[str, int, int]] = set()


class RunFolderError(OpgenError):
    """A damaged bookkeeping file of a run folder (timings.json, a stage record)."""


def read_json_file(path: str | os.PathLike):
    """`json.loads` of a run folder's file; a damaged one raises RunFolderError naming it."""
    p = Path(path)
    try:
        return json.loads(p.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise RunFolderError(f"{p} is damaged (not valid JSON: {e}); delete it to start it afresh "
                             f"(it only holds bookkeeping), or restore it") from None


def _files(root: Path, outputs: Sequence[str]) -> list[Path]:
    out = []
    for o in outputs:
        p = root / o
        if p.is_dir():
            out += sorted(q for q in p.rglob("*") if q.is_file())
        elif p.exists():
            out.append(p)
    return out


def _crc(path: Path) -> int:
    crc = 0
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            crc = zlib.crc32(block, crc)
    return crc


def record_outputs(root: str | os.PathLike, outputs: Sequence[str]) -> dict[str, list[int]]:
    """{relative path: [size, crc32 or -1]} of every file under `outputs` (files or folders)."""
    root = Path(root)
    rec = {}
    for f in _files(root, outputs):
        st = f.stat()
        crc = _crc(f) if st.st_size <= CRC_MAX_BYTES else -1
        rec[f.relative_to(root).as_posix()] = [int(st.st_size), int(crc)]
        _VERIFIED.add((str(f), st.st_size, st.st_mtime_ns))
    return rec


def _readable(path: Path) -> bool:
    try:
        if path.suffix == ".json":
            json.loads(path.read_text())
        elif path.suffix in (".npz", ".zip"):
            with zipfile.ZipFile(path) as z:
                return z.testzip() is None
    except (OSError, ValueError, zipfile.BadZipFile, zlib.error, EOFError):
        return False
    return True


def verify_outputs(root: str | os.PathLike, outputs: Sequence[str], recorded: dict | None,
                   *, stage: str = "") -> bool:
    """True when the files under `outputs` are those the stage record lists (size, CRC).

    Without a list (a record of an older version), every JSON/npz output must be readable.
    A mismatch prints one line naming the file to stderr (the stage then runs again).
    """
    root = Path(root)

    def bad(rel: str, why: str) -> bool:
        print(f"[{stage or 'stage'}] {rel}: {why}; the stage runs again", file=sys.stderr)
        return False

    if recorded is None:
        for f in _files(root, outputs):
            if not _readable(f):
                return bad(f.relative_to(root).as_posix(), "damaged (unreadable)")
        return True
    on_disk = {f.relative_to(root).as_posix(): f for f in _files(root, outputs)}
    for rel, (size, crc) in recorded.items():
        f = on_disk.get(rel)
        if f is None:
            return bad(rel, "missing since the stage finished")
        st = f.stat()
        if st.st_size != size:
            return bad(rel, f"{st.st_size} bytes, {size} when the stage finished (truncated or rewritten)")
        sig = (str(f), st.st_size, st.st_mtime_ns)
        if crc >= 0 and sig not in _VERIFIED:
            if _crc(f) != crc:
                return bad(rel, "its checksum changed since the stage finished (corrupt)")
            _VERIFIED.add(sig)
    return True
