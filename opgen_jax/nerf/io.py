"""Saving and loading fields with orbax (arrays) plus a JSON copy of the static config."""

from __future__ import annotations

import json
import os
import shutil
import uuid
from pathlib import Path

import jax
import jax.numpy as jnp
import orbax.checkpoint as ocp

from opgen_jax.errors import CheckpointError, ConfigError
from opgen_jax.nerf.config import NerfConfig
from opgen_jax.nerf.field import Field, init_field

__all__ = ["save_field", "load_field"]

_CONFIG = "nerf_config.json"
_STATE = "state"
_FORMAT = 1


def _arrays(field: Field) -> dict:
    return {"params": field.params, "occ_density": field.occ_density, "occ_bits": field.occ_bits}


def save_field(field: Field, path: str | os.PathLike) -> Path:
    """Write `field` to directory `path` (replaced atomically if it exists).

    The checkpoint is built in a sibling temporary directory and renamed into place, so a
    killed run never leaves a half checkpoint under `path`.

    Returns:
      the checkpoint directory.
    """
    path = Path(path).absolute()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{uuid.uuid4().hex[:8]}")
    try:
        with ocp.StandardCheckpointer() as ckptr:
            ckptr.save(tmp / _STATE, jax.device_get(_arrays(field)))
            ckptr.wait_until_finished()
        (tmp / _CONFIG).write_text(json.dumps({"format": _FORMAT, "config": field.cfg.to_dict()},
                                              indent=1))
        if path.exists():
            old = path.with_name(f".{path.name}.old-{uuid.uuid4().hex[:8]}")
            path.rename(old)
            tmp.rename(path)
            shutil.rmtree(old, ignore_errors=True)
        else:
            tmp.rename(path)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return path


def load_field(path: str | os.PathLike) -> Field:
    """Read a field written by `save_field`.

    Raises:
      CheckpointError: the directory or its config is missing, or its arrays do not match the
        shapes its config implies.
    """
    path = Path(path).absolute()
    cfg_file = path / _CONFIG
    if not path.is_dir() or not cfg_file.is_file() or not (path / _STATE).exists():
        raise CheckpointError(
            f"no radiance-field checkpoint at {path} (expected {_CONFIG} and {_STATE}/); "
            "fit one first (opgen generate) or point to the run's nerf/ directory")
    try:
        meta = json.loads(cfg_file.read_text())
        cfg = NerfConfig.from_dict(meta["config"])
    except (json.JSONDecodeError, KeyError, TypeError, ConfigError) as e:
        raise CheckpointError(f"{cfg_file} is not a valid nerf config: {e}") from e
    if meta.get("format") != _FORMAT:
        raise CheckpointError(f"{cfg_file}: checkpoint format {meta.get('format')!r}, expected {_FORMAT}")
    template = init_field(cfg, jax.random.key(0))
    abstract = jax.tree.map(ocp.utils.to_shape_dtype_struct, _arrays(template))
    try:
        with ocp.StandardCheckpointer() as ckptr:
            restored = ckptr.restore(path / _STATE, abstract)
    except Exception as e:  # orbax raises assorted ValueError/KeyError on structure mismatch
        raise CheckpointError(
            f"checkpoint {path / _STATE} does not match its config {cfg_file}: {e}") from e
    for name in ("occ_density", "occ_bits"):
        if restored[name].shape != template.__getattribute__(name).shape:
            raise CheckpointError(f"{path}: {name} has shape {restored[name].shape}, "
                                  f"config implies {template.__getattribute__(name).shape}")
    return Field(params=jax.tree.map(jnp.asarray, restored["params"]),
                 occ_density=jnp.asarray(restored["occ_density"]),
                 occ_bits=jnp.asarray(restored["occ_bits"]), cfg=cfg)
