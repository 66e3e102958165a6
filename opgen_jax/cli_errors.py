"""What the CLI prints, in one line, for an error the user's files or machine caused.

`user_error_message` maps the project's `OpgenError`s, OS errors on the run folder (read-only,
not a folder, disk full, ...) and damaged files (truncated JSON, npz, zarr chunks) to one line
naming the file and what to do; anything else is a bug and keeps its traceback (return None).
`OPGEN_TRACEBACK=1` keeps the traceback of the OS and file errors too.
"""

from __future__ import annotations

import errno
import json
import os
import re
import zipfile
import zlib
from pathlib import Path

from opgen_jax.errors import OpgenError

__all__ = ["user_error_message", "describe_os_error", "damaged_file_in_traceback"]

_TEMPORARY = re.compile(r"\.(.+)\.(?:tmp|old)-[0-9a-f]{8}")
_OS_HINTS = {
    errno.ENOENT: "no such file or folder",
    errno.EACCES: "permission denied: the run folder must be writable (fix its permissions or give another run_dir=)",
    errno.EPERM: "operation not permitted: the run folder must be writable (give another run_dir=)",
    errno.EROFS: "read-only file system: the run folder must be writable (give a run_dir= on a writable disk)",
    errno.ENOTDIR: "a part of this path is a file, not a folder (give run_dir= a folder path)",
    errno.EISDIR: "is a folder where a file was expected",
    errno.ENOSPC: "no space left on the device: free some space or give a run_dir= on another disk "
                  "(files are written atomically: the finished ones were kept as they were)",
    errno.EDQUOT: "disk quota exceeded: free some space or give a run_dir= on another disk",
    errno.ENAMETOOLONG: "file name too long (shorten run_dir= or the swept options)",
    errno.EMFILE: "too many open files (raise `ulimit -n`)",
}


def describe_os_error(e: OSError) -> str:
    """One line for an OS error: the file, what happened and what to do."""
    name = str(e.filename) if e.filename is not None else ""
    m = _TEMPORARY.fullmatch(Path(name).name) if name else None
    if m:  # an atomic write's temporary sibling (opgen_jax.io.atomic_path): name the file being written
        name = str(Path(name).with_name(m.group(1)))
    if e.errno == errno.EEXIST and name and Path(name).is_file():
        text = "exists and is a file, not a folder (give run_dir= a folder path)"
    else:
        text = _OS_HINTS.get(e.errno, e.strerror or str(e))
    code = errno.errorcode.get(e.errno, "") if e.errno is not None else ""
    where = f"{name}: " if name else ""
    return f"{where}{text}" + (f" [{code}]" if code else "") if (name or e.strerror) else str(e)


# a damaged file shows as one of these where it is parsed, without the file's name
_DAMAGE = {
    json.JSONDecodeError: (".json",),
    zipfile.BadZipFile: (".npz", ".zip"),
    zlib.error: (".npz", ".zip", ".png"),
    EOFError: (".npz", ".npy"),
}


def damaged_file_in_traceback(e: BaseException, suffixes: tuple[str, ...]) -> Path | None:
    """The file being read when `e` was raised: the innermost frame's local naming an existing file
    with one of `suffixes` (json.loads and np.load do not say which file they parse)."""
    tb, frames = e.__traceback__, []
    while tb is not None:
        frames.append(tb.tb_frame)
        tb = tb.tb_next
    for frame in reversed(frames):
        for value in frame.f_locals.values():
            if isinstance(value, (str, os.PathLike)) and str(value).endswith(suffixes):
                try:
                    if Path(value).is_file():
                        return Path(value)
                except (OSError, ValueError):
                    continue
    return None


def user_error_message(e: BaseException) -> str | None:
    """The one line the CLI prints for `e`, or None when `e` is a bug (the traceback stays)."""
    if isinstance(e, OpgenError):
        return str(e)
    if os.environ.get("OPGEN_TRACEBACK", "") not in ("", "0"):
        return None
    if isinstance(e, OSError):
        return describe_os_error(e)
    for kind, suffixes in _DAMAGE.items():
        if isinstance(e, kind):
            f = damaged_file_in_traceback(e, suffixes)
            if f is None:
                return None
            first = str(e).splitlines()[0] if str(e) else ""
            return (f"{f}: damaged or truncated file ({type(e).__name__}: {first}); delete it to have the "
                    "stage that writes it run again, or restore it")
    return None
