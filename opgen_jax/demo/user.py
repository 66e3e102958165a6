"""The user's own demonstration (`opgen run demo=<path>`): validated, copied in, never overwritten.

`demo=<path to a .zarr folder or .npz file>` replaces the scripted demonstration: the file is
read and checked by `load_demo`, written into `<run>/demo/demo.zarr` (re-encoded in the
project's layout, whatever the source format) and its origin recorded in `<run>/demo/origin.json`
(source path, content digest). From then on the run folder's demo is the user's: a later command
without `demo=` uses it, the scripted recorder never replaces it, and `demo=<another file>` on the
same folder is refused (use a new `run_dir=`). A `demo.zarr` put into `<run>/demo/` by hand,
without a record, is refused rather than overwritten.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from opgen_jax.errors import ConfigError

__all__ = ["content_digest", "user_demo_key", "check_user_demo",
           "provide_user_demo", "ORIGIN"]

ORIGIN = Path("demo") / "origin.json"
DEMO = Path("demo") / "demo.zarr"
_DIGESTS: dict[tuple, str] = {}


def content_digest(path: str | os.PathLike) -> str:
    """sha256 of a file, or of a folder's files (relative names and bytes), cached by their stats."""
    p = Path(path)
    files = [p] if p.is_file() else sorted(q for q in p.rglob("*") if q.is_file())
    sig = (str(p.resolve()), tuple((str(f), f.stat().st_size, f.stat().st_mtime_ns) for f in files))
    if sig in _DIGESTS:
        return _DIGESTS[sig]
    h = hashlib.sha256()
    for f in files:
        h.update(str(f.relative_to(p) if f != p else f.name).encode() + b"\0")
        with open(f, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    _DIGESTS[sig] = h.hexdigest()
    return _DIGESTS[sig]


def _origin(root: Path) -> dict | None:
    f = root / ORIGIN
    if not f.exists():
        return None
    try:
        return json.loads(f.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ConfigError(f"{f} is damaged ({type(e).__name__}: {e}); it records where the run's demonstration "
                          "came from: restore it, or start a new run_dir=") from None


def user_demo_key(cfg, run_root: str | os.PathLike, task_key: str) -> str | None:
    """The demo stage's cache key when the run's demo is the user's, else None (scripted).

    The key follows the demo's content (not its path or the recorder's options), so every later
    stage is cached against the demonstration it was made from.
    """
    src = getattr(cfg, "demo_file", None)
    if src:
        digest = content_digest(src)
    else:
        origin = _origin(Path(run_root)) if run_root is not None else None
        if origin is None:
            return None
        digest = origin["digest"]
    return "user-" + hashlib.sha256(f"{task_key}:{digest}".encode()).hexdigest()[:16]


def check_user_demo(cfg) -> None:
    """Refuses, before anything is written, a `demo=` that would replace a run folder's user demo,
    and a hand-placed `<run>/demo/demo.zarr` that the scripted recorder would overwrite.

    Raises:
      ConfigError: naming the run folder, the recorded source and what to do instead.
    """
    if not cfg.run_dir:
        return
    root = Path(cfg.run_dir)
    if not root.is_dir():
        return
    origin = _origin(root)
    src = getattr(cfg, "demo_file", None)
    if src and origin is not None and origin.get("digest") != content_digest(src):
        raise ConfigError(f"run_dir={root} was made from the user demonstration {origin.get('source')} "
                          f"({ORIGIN}); demo={src} is a different one, and a run's demonstration is never "
                          "replaced: give it a new run_dir=")
    if origin is None and not src and (root / DEMO).exists() and not _recorded_by_opgen(root):
        raise ConfigError(f"{root / DEMO} was not recorded by opgen (no stage record in {root / '.stages'}); "
                          f"to run on it, pass demo={root / DEMO}; to record a scripted demo, move it away first")


def _recorded_by_opgen(root: Path) -> bool:
    stages = root / ".stages"
    return (stages / "demo.json").exists() or (stages / "demo.started.json").exists()


def _contact_sheet(demo, path: Path, title: str) -> None:
    from opgen_jax.report.images import contact_sheet, save_png

    idx = np.unique(np.concatenate([np.linspace(0, demo.num_frames - 1, 24).round().astype(int),
                                    [demo.bottleneck_index]]))
    labels = [f"t={i / demo.fps:.2f}s {'skill' if i >= demo.bottleneck_index else 'motion'}" for i in idx]
    save_png(contact_sheet(demo.images[idx], labels, cols=8, scale=2, title=title), path)


def provide_user_demo(cfg, run, key: str, *, log: Callable[[str], None] = print) -> bool:
    """The demo stage when the demonstration is the user's; False when it is the scripted one.

    With `demo=<path>` the file is validated (`load_demo`), written to `<run>/demo/demo.zarr`
    with a contact sheet and `demo/origin.json`, once; later calls reuse it. Without `demo=`, a
    run folder whose demo came from a user keeps it (a damaged copy is an error, never a reason
    to record a scripted one).

    Args:
      cfg: the run's `OpgenConfig` (`demo_file`).
      run: its `RunDir`.
      key: the demo stage's cache key (`user_demo_key`).
      log: progress lines.

    Returns:
      True when the run's demo is the user's (the scripted stage must not run).

    Raises:
      ConfigError: a different user demo for this folder, a damaged copy, or a hand-placed store.
      DemoError: the user's file fails validation.
    """
    from opgen_jax.demo.io import load_demo, save_demo
    from opgen_jax.io import write_json
    from opgen_jax.rundir import run_stage

    check_user_demo(cfg)
    root = Path(run.root)
    src = getattr(cfg, "demo_file", None)
    origin = _origin(root)
    if not src:
        if origin is None:
            return False
        if not run.is_done("demo", key, [str(DEMO)]):
            raise ConfigError(f"{root / DEMO}, the user demonstration copied from {origin.get('source')}, is "
                              f"missing or damaged; pass demo={origin.get('source')} again to copy it in")
        log(f"[demo] using the user demonstration copied from {origin.get('source')} ({ORIGIN})")
        return True

    def copy_in() -> None:
        demo = load_demo(src)
        dest = root / DEMO
        if Path(src).resolve() != dest.resolve():  # a store put in place by hand is kept as it is
            save_demo(demo, run.path(*DEMO.parts))
        _contact_sheet(demo, run.path("demo", "contact_sheet.png"),
                       f"user demonstration {Path(src).name}: {demo.num_frames} frames at {demo.fps:.0f} Hz, "
                       f"bottleneck at frame {demo.bottleneck_index}")
        write_json({"source": str(Path(src).resolve()), "digest": content_digest(src),
                    "format": "npz" if Path(src).suffix == ".npz" else "zarr", "frames": demo.num_frames,
                    "task": demo.task, "copied": _dt.datetime.now().isoformat(timespec="seconds")},
                   run.path(*ORIGIN.parts))
        log(f"[demo] copied the user demonstration {src} into {dest} ({demo.num_frames} frames)")

    run_stage(run, "demo", key, [str(DEMO)], copy_in, log=log)
    return True
