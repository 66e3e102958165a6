"""Quiet Warp start-up: no banner and no "CUDA driver not found" line unless OPGEN_WARP_VERBOSE=1."""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile

__all__ = ["init_warp", "cuda_device_count", "VERBOSE_ENV"]

VERBOSE_ENV = "OPGEN_WARP_VERBOSE"

# Printed by warp's native library straight to file descriptor 2 (fprintf in cuda_util.cpp) on
# every machine without an NVIDIA driver, so no warp setting silences it; it is filtered out of
# what warp writes during `wp.init()` instead, and everything else is passed on.
_NOISE = ("Could not find or load the NVIDIA CUDA driver",)


def _verbose() -> bool:
    return os.environ.get(VERBOSE_ENV, "") not in ("", "0", "false", "no")


@contextlib.contextmanager
def _filtered_stderr(noise: tuple[str, ...]):
    """Redirects file descriptor 2 to a temporary file, then copies back the lines without `noise`."""
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # stderr replaced by an object without a descriptor
        yield
        return
    sys.stderr.flush()
    saved = os.dup(fd)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), fd)
        try:
            yield
        finally:
            sys.stderr.flush()
            os.dup2(saved, fd)
            os.close(saved)
            tmp.seek(0)
            kept = [ln for ln in tmp.read().decode(errors="replace").splitlines(keepends=True)
                    if not any(n in ln for n in noise)]
            if kept:
                sys.stderr.write("".join(kept))
                sys.stderr.flush()


def init_warp():
    """Initialises warp once, quietly unless `OPGEN_WARP_VERBOSE=1`, and returns the module.

    Every later `wp.init()` elsewhere is then a no-op, so calling this first (the CLI and
    `pipeline.warp_device` do) keeps every command's output free of warp's start-up lines.
    """
    import warp as wp

    if _verbose():
        wp.init()
        return wp
    if hasattr(wp.config, "log_level"):  # warp >= 1.10; `quiet` before that
        wp.config.log_level = max(int(wp.config.log_level), int(getattr(wp, "LOG_WARNING", 30)))
    wp.config.quiet = True
    with _filtered_stderr(_NOISE):
        wp.init()
    return wp


def cuda_device_count() -> int:
    """CUDA devices warp can use (0 without an NVIDIA driver or card)."""
    try:
        wp = init_warp()
        return int(wp.get_cuda_device_count())
    except Exception:  # noqa: BLE001 - a broken CUDA install means no usable GPU, which the caller reports
        return 0
