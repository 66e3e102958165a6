"""A run folder's lock: one process at a time writes into `<run>/`, the holder's PID in `<run>/.lock`.

An OS file lock (`fcntl.flock`) on `<run>/.lock`, held for the life of the process: the kernel
releases it when the holder exits or is killed, so a lock left by a dead process is no lock at
all and the next command takes it over (the PID written inside is then overwritten). A second
process on the same folder fails at once with `RunLockedError` naming the holder's PID, instead
of both writing the same files (the first one's result was silently lost before).

`flock` is advisory and local to a host; on network file systems without lock support (some NFS
set-ups) it may not exclude a process on another machine (docs/reliability.md).
"""

from __future__ import annotations

import os
import socket
import sys
from pathlib import Path

from opgen_jax.errors import ConfigError

__all__ = ["RunLockedError", "acquire_run_lock", "held_run_locks", "release_run_lock", "lock_holder", "LOCK_NAME"]

LOCK_NAME = ".lock"

# resolved run folder -> the open file whose description holds the lock (kept open: closing it
# would release the lock). A process takes each folder's lock once; later calls are no-ops.
_HELD: dict[Path, object] = {}


class RunLockedError(ConfigError):
    """Another live process holds the run folder's lock."""


def lock_holder(run_dir: str | os.PathLike) -> str:
    """What `<run>/.lock` says about its holder ("pid 123 on host, since ..."), or "" if unknown."""
    try:
        text = (Path(run_dir) / LOCK_NAME).read_text().strip()
    except OSError:
        return ""
    fields = dict(line.split("=", 1) for line in text.splitlines() if "=" in line)
    if "pid" not in fields:
        return ""
    where = f" on {fields['host']}" if fields.get("host") else ""
    cmd = f" ({fields['command']})" if fields.get("command") else ""
    return f"pid {fields['pid']}{where}{cmd}"


def acquire_run_lock(run_dir: str | os.PathLike, *, command: str | None = None) -> Path:
    """Takes `<run_dir>/.lock` for this process (creating `run_dir`), or fails at once.

    Args:
      run_dir: the run folder.
      command: what the holder runs, written into the lock file for the message of a second one.

    Returns:
      The lock file's path.

    Raises:
      RunLockedError: another live process holds the lock (the message names its PID).
      OSError: the folder cannot be created or written (the CLI turns it into one line).
    """
    import fcntl

    root = Path(run_dir)
    root.mkdir(parents=True, exist_ok=True)
    key = root.resolve()
    path = root / LOCK_NAME
    if key in _HELD:
        return path
    # "a+" neither truncates (the holder's PID stays readable until we own the lock) nor fails
    # when the file exists
    f = open(path, "a+")  # noqa: SIM115 - held open for the life of the process
    try:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.close()
        holder = lock_holder(root) or "another process (its PID is not written yet)"
        raise RunLockedError(
            f"run_dir={root} is in use by {holder}: wait for it to finish, stop it, or give this command "
            "another run_dir=") from None
    except OSError:
        f.close()
        raise
    f.seek(0)
    f.truncate()
    cmd = command if command is not None else " ".join(["opgen", *sys.argv[1:]])[:300]
    f.write(f"pid={os.getpid()}\nhost={socket.gethostname()}\ncommand={cmd}\n")
    f.flush()
    _HELD[key] = f
    return path


def held_run_locks() -> list[Path]:
    """The (resolved) run folders whose lock this process holds."""
    return list(_HELD)


def release_run_lock(run_dir: str | os.PathLike | None = None) -> None:
    """Releases this process's lock on `run_dir` (every lock it holds when None).

    The lock file stays (removing it would let a waiting process lock a file that a third one
    then re-creates); its content names the last holder.
    """
    keys = list(_HELD) if run_dir is None else [Path(run_dir).resolve()]
    for key in keys:
        f = _HELD.pop(key, None)
        if f is not None:
            f.close()  # closing the only descriptor releases the flock
