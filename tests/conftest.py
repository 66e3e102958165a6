"""Test settings: CPU only (the GPU paths carry the `gpu` marker), deterministic hypothesis, and
one persistent XLA compilation cache for the whole session."""

import atexit
import os
import shutil
import tempfile

os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")

# The suite compiles the same programs many times over: every `opgen` subprocess (test_cli,
# test_pipeline, the sweeps) compiles its stages afresh, and so do the tests' own runs of one
# config. A compilation cache on disk, inherited by the subprocesses and by pytest-xdist's workers
# (set here, in the controlling process, before they start), compiles each program once per
# session; a cached executable is the one XLA compiled, so no number changes. Fresh per session
# (and removed after it) so that no test can pass on an executable of an older checkout; one the
# user set (JAX_COMPILATION_CACHE_DIR) is left alone.
if "JAX_COMPILATION_CACHE_DIR" not in os.environ:
    _cache = tempfile.mkdtemp(prefix="opgen-test-xla-cache-")
    os.environ["JAX_COMPILATION_CACHE_DIR"] = _cache
    atexit.register(shutil.rmtree, _cache, ignore_errors=True)
# JAX caches only programs that took a second or more to compile; most of the suite's are tiny and
# compiled over and over (every training run of a test builds its step afresh): cache them all.
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")

from hypothesis import settings  # noqa: E402

settings.register_profile("ci", max_examples=30, deadline=None, derandomize=True)
settings.load_profile("ci")
