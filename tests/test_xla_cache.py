"""The opgen commands' persistent compilation cache (`opgen_jax.cli.compilation_cache`): where it
goes, how it is turned off, that a user's own setting wins, and that a process really writes it."""

import os
import subprocess
import sys

from opgen_jax.cli import compilation_cache


def _env(monkeypatch, **kw):
    monkeypatch.delenv("JAX_COMPILATION_CACHE_DIR", raising=False)  # the suite sets its own
    monkeypatch.delenv("OPGEN_XLA_CACHE", raising=False)
    for k, v in kw.items():
        monkeypatch.setenv(k, v)


def test_cache_folder_choice(monkeypatch, tmp_path):
    _env(monkeypatch, OPGEN_XLA_CACHE=str(tmp_path / "c"))
    assert compilation_cache() == str(tmp_path / "c")
    assert (tmp_path / "c").is_dir() and os.environ["JAX_COMPILATION_CACHE_DIR"] == str(tmp_path / "c")

    _env(monkeypatch, OPGEN_XLA_CACHE="0")
    assert compilation_cache() is None and "JAX_COMPILATION_CACHE_DIR" not in os.environ

    _env(monkeypatch, JAX_COMPILATION_CACHE_DIR=str(tmp_path / "mine"), OPGEN_XLA_CACHE=str(tmp_path / "c2"))
    assert compilation_cache() == str(tmp_path / "mine") and not (tmp_path / "c2").exists()

    _env(monkeypatch, HOME=str(tmp_path / "home"))
    assert compilation_cache() == str(tmp_path / "home" / ".cache" / "opgen_jax" / "xla")


def test_unmakeable_folder_leaves_the_cache_off(monkeypatch, tmp_path):
    (tmp_path / "file").write_text("not a folder")
    _env(monkeypatch, OPGEN_XLA_CACHE=str(tmp_path / "file" / "xla"))
    assert compilation_cache() is None and "JAX_COMPILATION_CACHE_DIR" not in os.environ


def test_a_process_writes_the_cache(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "JAX_COMPILATION_CACHE_DIR"}
    env["OPGEN_XLA_CACHE"] = str(tmp_path / "xla")
    code = ("from opgen_jax.cli import compilation_cache; compilation_cache(); import jax, jax.numpy as jnp; "
            "jax.config.update('jax_persistent_cache_min_compile_time_secs', 0); "
            "print(float(jax.jit(lambda x: jnp.sin(x) * 3)(jnp.ones(3)).sum()))")
    subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True, timeout=120)
    assert any((tmp_path / "xla").iterdir())
