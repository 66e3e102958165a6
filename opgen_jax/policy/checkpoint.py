"""Policy checkpoints: orbax managers of `checkpoints/latest` and `checkpoints/best`, save and
restore of a TrainState with its metadata, and the run's `config.json`."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import jax
import numpy as np

from opgen_jax.errors import CheckpointError, ConfigError
from opgen_jax.io import write_json
from opgen_jax.policy.config import PolicyConfig
from opgen_jax.policy.trainer import Trainer, TrainState

__all__ = ["CONFIG_FILE", "restore_checkpoint", "read_saved_config", "best_record"]

CONFIG_FILE = "config.json"
_FORMAT = 1

# Called as WRITE_HOOK(what, path) before each file the training stage writes (what: "config",
# "best", "latest", "metrics"); the kill tests raise from it to stop a run at every write.
WRITE_HOOK: Callable[[str, Path], None] | None = None


def _before_write(what: str, path: Path) -> None:
    if WRITE_HOOK is not None:
        WRITE_HOOK(what, Path(path))


def write_run_file(obj: dict, path: Path, what: str) -> None:
    """Writes `config.json` / `metrics.json` of a policy folder (atomically)."""
    _before_write(what, path)
    write_json(obj, path)


def _managers(out_dir: Path):
    import orbax.checkpoint as ocp

    # a kill -9 mid-save leaves orbax temporaries behind: clear them when training resumes
    opts = ocp.CheckpointManagerOptions(max_to_keep=1, create=True, cleanup_tmp_directories=True)
    return (ocp.CheckpointManager((out_dir / "checkpoints" / "latest").absolute(), options=opts),
            ocp.CheckpointManager((out_dir / "checkpoints" / "best").absolute(), options=opts))


def _save(mgr, state: TrainState, meta: dict, what: str = "latest") -> None:
    import orbax.checkpoint as ocp

    _before_write(what, Path(mgr.directory))
    step = int(state.step)
    if jax.process_count() == 1:
        # orbax's cost is per array, and a host array costs it about half a device one: a TrainState
        # of 645 arrays took 1.6 s per save against 0.8 s once copied (2-core CPU, orbax 0.12). Over
        # several processes an array is not fully addressable and device_get cannot fetch it.
        state = jax.device_get(state)
    mgr.save(step, args=ocp.args.Composite(state=ocp.args.StandardSave(state),
                                           meta=ocp.args.JsonSave(meta)), force=True)
    mgr.wait_until_finished()


def _path_shapes(tree) -> dict[str, tuple]:
    """`{"a.b.c": shape}` of a tree's array leaves; simple key strings spell dataclass fields and
    dict keys alike (a TrainState and the dict orbax's metadata gives for it)."""
    return {jax.tree_util.keystr(path, simple=True, separator="."): tuple(leaf.shape)
            for path, leaf in jax.tree_util.tree_leaves_with_path(tree) if hasattr(leaf, "shape")}


def _shape_mismatch(mgr, step: int, target) -> str | None:
    """What differs between the stored state's array shapes and the target's, from the checkpoint's
    metadata alone (None when they agree, or when the metadata cannot be read). Checked before the
    restore: orbax reads the arrays concurrently, and a mismatch would leave one unretrieved error
    per array in the log besides the one raised."""
    try:
        stored = _path_shapes(mgr.item_metadata(step)["state"])
    except Exception:  # an older layout without metadata: the restore itself will tell
        return None
    want = _path_shapes(target)
    if not stored:
        return None
    if set(stored) != set(want):
        extra, missing = sorted(set(stored) - set(want)), sorted(set(want) - set(stored))
        return f"other arrays (stored but not in the config: {extra[:3]}; in the config but not stored: {missing[:3]})"
    diff = [f"{k}: stored {stored[k]}, config {want[k]}" for k in sorted(want) if stored[k] != want[k]]
    return None if not diff else f"{len(diff)} arrays of other shapes, e.g. {'; '.join(diff[:3])}"


def restore_checkpoint(ckpt_dir: Path, trainer: Trainer, step: int | None = None) -> tuple[TrainState, dict]:
    """Restores (state, meta) from an orbax CheckpointManager folder.

    Raises:
      CheckpointError: no checkpoint there, or its arrays do not fit the config's structure.
    """
    import orbax.checkpoint as ocp

    ckpt_dir = Path(ckpt_dir).absolute()
    if not ckpt_dir.is_dir():
        raise CheckpointError(f"no checkpoint folder {ckpt_dir}")
    handlers = {"state": ocp.StandardCheckpointHandler(), "meta": ocp.JsonCheckpointHandler()}
    with ocp.CheckpointManager(ckpt_dir, item_handlers=handlers) as mgr:  # closed after use
        step = mgr.latest_step() if step is None else step
        if step is None:
            raise CheckpointError(f"no checkpoint in {ckpt_dir}")
        target = trainer.abstract_state()
        mismatch = _shape_mismatch(mgr, step, target)
        if mismatch is not None:
            raise CheckpointError(f"checkpoint {ckpt_dir}/{step} does not match the policy config "
                                  f"(written by an incompatible config?): {mismatch}")
        # one process: read into host arrays (about half the per-array cost, as in _save), then
        # replicate them onto the sharding the steps expect; several processes restore as before
        single = jax.process_count() == 1
        want = jax.tree.map(lambda x: np.empty(x.shape, x.dtype), target) if single else target
        try:
            out = mgr.restore(step, args=ocp.args.Composite(state=ocp.args.StandardRestore(want),
                                                           meta=ocp.args.JsonRestore()))
        except Exception as e:  # orbax raises ValueError / KeyError / FileNotFoundError variously
            raise CheckpointError(
                f"checkpoint {ckpt_dir}/{step} does not match the policy config "
                f"(written by an incompatible config?): {type(e).__name__}: {str(e)[:300]}"
            ) from None
    state = out["state"]
    if not isinstance(state, TrainState):
        state = jax.tree.unflatten(jax.tree.structure(target), jax.tree.leaves(state))
    if single:
        state = trainer._replicate(state)
    return state, dict(out["meta"])


def read_saved_config(out_dir: Path) -> tuple[PolicyConfig, dict]:
    """Reads `<out_dir>/config.json` -> (PolicyConfig, action_stats dict of (D,) lists)."""
    path = Path(out_dir) / CONFIG_FILE
    if not path.is_file():
        raise CheckpointError(f"missing {path}: not a policy folder written by `opgen train`")
    try:
        blob = json.loads(path.read_text())
        cfg = PolicyConfig.from_dict(blob["policy"])
        stats = blob["action_stats"]
    except (json.JSONDecodeError, KeyError, TypeError, ConfigError) as e:
        raise CheckpointError(f"{path} is unreadable or from an incompatible version: {e}") from None
    return cfg, stats


def best_record(out_dir: Path) -> tuple[int, float] | None:
    """(step, validation loss) of the checkpoint in `<out_dir>/checkpoints/best`, read from the
    checkpoint's own metadata; None when it holds none. The best checkpoint is the authority on
    which step is best: `metrics.json` is written after it, and a resumed run takes it from here.
    """
    import orbax.checkpoint as ocp

    best_dir = (Path(out_dir) / "checkpoints" / "best").absolute()
    if not best_dir.is_dir():
        return None
    with ocp.CheckpointManager(best_dir) as mgr:
        step = mgr.latest_step()
        if step is None:
            return None
        meta = mgr.restore(step, args=ocp.args.Composite(meta=ocp.args.JsonRestore()))["meta"]
    return int(step), float(meta["best_val_loss"])
