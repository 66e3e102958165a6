"""The training run `train_policy`: dataset upload, resume, evaluation, checkpoints, metrics."""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from opgen_jax.augment.dataset import AugmentedDataset, load_dataset
from opgen_jax.distributed import is_primary
from opgen_jax.errors import CheckpointError, DatasetError
from opgen_jax.policy.checkpoint import (
    _FORMAT,
    CONFIG_FILE,
    _managers,
    _save,
    best_record,
    restore_checkpoint,
    write_run_file,
)
from opgen_jax.policy.config import SCHEDULE_FIELDS, PolicyConfig
from opgen_jax.policy.data import Normalizer
from opgen_jax.policy.trainer import (
    DeviceData,
    Trainer,
    TrainState,
    _raw_key,
    get_trainer,
    split_episodes,
)

__all__ = ["train_policy", "ModelRun", "NOT_TRAINING_FIELDS"]

# Options that change neither the numbers nor the files of a run: a run may resume with others.
NOT_TRAINING_FIELDS = SCHEDULE_FIELDS | {"steps_per_call", "num_devices"}


def _check_dataset(ds: AugmentedDataset, cfg: PolicyConfig, where) -> None:
    s = cfg.image_size
    if ds.img.shape[1:] != (s, s, 3):
        raise DatasetError(f"{where}: data/img has shape {ds.img.shape}, expected (K, {s}, {s}, 3) "
                           f"for policy.image_size={s}")
    want = (cfg.pred_horizon, cfg.action_dim)
    if ds.action.shape[1:] != want:
        raise DatasetError(f"{where}: data/action has shape {ds.action.shape}, expected (K, {want[0]}, "
                           f"{want[1]}) for policy.pred_horizon={want[0]}, action_dim={want[1]}")


def _fresh_history() -> dict:
    return {"train_loss": [], "val_loss": [], "eval_steps": [], "best_val_loss": None, "best_step": None}


class ModelRun:
    """One model's side of a training run: its dataset and split, its policy folder (config.json,
    checkpoints, metrics.json), resume and the evaluation bookkeeping. `train_policy` drives one,
    `train_group` several on one vmapped state; both write the same files in the same order.

    Writes at an evaluation go best checkpoint -> latest checkpoint -> metrics.json, and a resumed
    run takes the best step from the best checkpoint's own metadata, so that a kill at any instant
    leaves `metrics.json`'s `best_step` naming the policy in `checkpoints/best` once the run ends.

    Args:
      dataset_path, out_dir, cfg, key, resume: as `train_policy`.
      trainer: the (single-model) Trainer of `cfg`, for the state's structure.
      primary: whether this process writes the JSON files.

    Attributes:
      state: the restored (or fresh) TrainState; the driver takes it over.
      host: the DeviceData in host arrays.
    """

    def __init__(self, dataset_path, out_dir, cfg: PolicyConfig, key, trainer: Trainer, *, resume: bool = True,
                 primary: bool = True):
        self.out_dir, self.cfg, self.primary = Path(out_dir), cfg, primary
        out_dir = self.out_dir
        ds = load_dataset(dataset_path)
        _check_dataset(ds, cfg, dataset_path)
        stats = {k: v.tolist() for k, v in ds.stats.items()}
        # `group` only schedules the training: a policy folder reads the same whichever way it was trained
        policy = {k: v for k, v in cfg.to_dict().items() if k != "group"}
        saved = {"format": _FORMAT, "policy": policy, "action_stats": stats}
        k_state, k_split = jax.random.split(_raw_key(key))
        latest_dir = out_dir / "checkpoints" / "latest"
        state = None
        history = _fresh_history()
        if resume and (out_dir / CONFIG_FILE).is_file() and latest_dir.is_dir():
            old = json.loads((out_dir / CONFIG_FILE).read_text())
            old_cfg = {k: v for k, v in old.get("policy", {}).items() if k not in NOT_TRAINING_FIELDS}
            new_cfg = {k: v for k, v in saved["policy"].items() if k not in NOT_TRAINING_FIELDS}
            if old_cfg != new_cfg:
                diff = sorted(k for k in set(old_cfg) | set(new_cfg) if old_cfg.get(k) != new_cfg.get(k))
                raise CheckpointError(f"{out_dir} holds a run with a different config (options {diff}); "
                                      "use a fresh output folder or resume=False")
            if not np.allclose(np.asarray(old["action_stats"]["min"]), ds.stats["min"]) or not np.allclose(
                    np.asarray(old["action_stats"]["max"]), ds.stats["max"]):
                raise CheckpointError(f"{out_dir} was trained on a dataset with other action statistics; "
                                      "use a fresh output folder or resume=False")
            try:
                state, history = restore_checkpoint(latest_dir, trainer)
            except CheckpointError:
                import orbax.checkpoint as ocp

                with ocp.CheckpointManager(latest_dir.absolute()) as mgr:
                    complete = mgr.latest_step() is not None
                if complete:
                    raise
                state = None  # killed before the first latest checkpoint was complete: start afresh
        if state is None:
            # A fresh run owns its checkpoint folders: leftovers (an earlier run, or a best
            # checkpoint saved just before a kill) would otherwise outrank its own saves.
            for d in (latest_dir, out_dir / "checkpoints" / "best"):
                shutil.rmtree(d, ignore_errors=True)
            state = trainer.init_state(k_state)
            history = _fresh_history()
        else:
            # The best checkpoint, not the latest one's copy of the history, says which step is
            # best: a kill between the two saves leaves them apart.
            rec = best_record(out_dir)
            history["best_step"], history["best_val_loss"] = rec if rec is not None else (None, None)
        self.state: TrainState | None = state
        self.history = history
        self.write(saved, out_dir / CONFIG_FILE, "config")

        train_idx, val_idx = split_episodes(ds.episode_ends, cfg.val_fraction, k_split)
        norm = Normalizer.from_min_max(ds.stats["min"], ds.stats["max"])
        action_norm = np.asarray(norm.normalize(jnp.asarray(ds.action)))
        self.host: DeviceData = trainer.host_data(ds.img, action_norm, train_idx, ds.weight, val_idx)
        self.num_train, self.num_val = int(len(train_idx)), int(len(val_idx))
        self.has_val = len(val_idx) > 0
        self.mgr_latest, self.mgr_best = _managers(out_dir)
        # Losses since the last evaluation; saved with a mid-window checkpoint so resume stays exact.
        self.window: list[np.ndarray] = [np.asarray(history.pop("window", []), np.float32)]
        self.pending_best: tuple[TrainState, dict] | None = None
        self.saved_step = int(state.step)  # the step of the checkpoints on disk (0: none yet)

    def write(self, obj: dict, path: Path, what: str) -> None:
        if self.primary:
            write_run_file(obj, path, what)

    def evaluated(self, state: TrainState, step: int, val: float | None) -> float:
        """Records an evaluation at `step` (val None: no validation split, the train loss stands in).
        An improved policy becomes the pending best (a device copy: the step donates `state`); at a
        checkpoint step (`checkpoint_due`) the pending best, then latest are written. Returns the
        validation loss."""
        history = self.history
        train_loss = float(np.concatenate(self.window).mean())
        self.window = []
        val = train_loss if val is None else float(val)
        history["train_loss"].append(train_loss)
        history["val_loss"].append(val)
        history["eval_steps"].append(step)
        if history["best_val_loss"] is None or val < history["best_val_loss"]:
            history["best_val_loss"], history["best_step"] = val, step
            self.pending_best = (jax.tree.map(jnp.copy, state), {k: (list(v) if isinstance(v, list) else v)
                                                                 for k, v in history.items()})
        if self.checkpoint_due(step):
            self.save(state)
        return val

    def checkpoint_due(self, step: int) -> bool:
        """Whether the evaluation at `step` writes the checkpoints (metrics.json follows them):
        every evaluation when `checkpoint_every` is 0, else the first evaluation at or past each
        multiple of it, and the last one."""
        every = self.cfg.checkpoint_every
        return not every or step >= self.cfg.num_steps or step // every > self.saved_step // every

    def save(self, state: TrainState, meta: dict | None = None) -> None:
        """Writes the pending best (if any), then latest with `meta` (default: the history)."""
        if self.pending_best is not None:
            _save(self.mgr_best, *self.pending_best, "best")
            self.pending_best = None
        _save(self.mgr_latest, state, self.history if meta is None else meta, "latest")
        self.saved_step = int(state.step)

    def finish(self, state: TrainState, step: int) -> None:
        """Stopped at `step` (stop_after or the end): the checkpoints unless written at `step`
        (latest mid-window with the window's losses), any pending best; closes the managers."""
        if self.saved_step != step or self.pending_best is not None:
            mid_window = step < self.cfg.num_steps and self.history["eval_steps"][-1:] != [step]
            self.save(state, {**self.history, "window": np.concatenate(self.window).tolist()} if mid_window else None)
        self.mgr_latest.close()
        self.mgr_best.close()

    def metrics(self, steps_per_s: float | None, num_devices: int, wall_s: float) -> dict:
        return {**self.history, "steps_per_s": steps_per_s, "num_train": self.num_train, "num_val": self.num_val,
                "num_devices": num_devices, "wall_s": wall_s}


class _Clock:
    """Steady-state steps/s: the first call of a run (compilation) is not counted."""

    def __init__(self):
        self.steps, self.seconds, self.first = 0, 0.0, True

    def add(self, n: int, dt: float) -> None:
        if self.first:
            self.first = False
        else:
            self.steps += n
            self.seconds += dt

    @property
    def rate(self) -> float | None:
        return self.steps / self.seconds if self.seconds > 0 else None


def train_policy(
    dataset_path,
    out_dir,
    cfg: PolicyConfig,
    key,
    *,
    progress: bool = True,
    resume: bool = True,
    stop_after: int | None = None,
    devices=None,
) -> dict:
    """Trains the diffusion policy on an augmented dataset.

    Writes `<out_dir>/config.json` (config + action statistics), `<out_dir>/checkpoints/latest`
    and `<out_dir>/checkpoints/best` (orbax), and `<out_dir>/metrics.json`, updated at every
    evaluation. If `out_dir` already holds a latest checkpoint and `resume`, training continues
    from it exactly (same losses as an uninterrupted run).

    Args:
      dataset_path: a `dataset.zarr` (or `.npz`) written by `save_dataset`.
      out_dir: the policy folder.
      cfg: the policy config.
      key: PRNG key (initialisation, split, batches, noise).
      progress: show a tqdm bar with loss and steps/s.
      resume: continue from `<out_dir>/checkpoints/latest` if present.
      stop_after: stop (after checkpointing) once this many steps are done in total; for
        time-limited jobs and the resume test.
      devices: data-parallel devices (default: `cfg.num_devices` local devices, 0 = all).

    Returns:
      metrics: {"train_loss": [...], "val_loss": [...], "eval_steps": [...], "steps_per_s",
      "best_step", "best_val_loss", "num_train", "num_val", "num_devices", "wall_s"}.

    Raises:
      DatasetError: a malformed dataset. CheckpointError: `out_dir` holds a run of another config
      or dataset.
    """
    from tqdm.auto import tqdm

    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    # Several processes (opgen_jax.distributed): all train, process 0 alone writes files and shows
    # progress (orbax coordinates the checkpoints itself); they start together.
    primary = is_primary()
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        multihost_utils.sync_global_devices("opgen train_policy start")

    trainer = get_trainer(cfg, devices)
    run = ModelRun(dataset_path, out_dir, cfg, key, trainer, resume=resume, primary=primary)
    state, run.state = run.state, None
    data = trainer._replicate(run.host)

    step = int(state.step)
    end = cfg.num_steps if stop_after is None else min(cfg.num_steps, stop_after)
    clock = _Clock()
    bar = tqdm(total=cfg.num_steps, initial=step, disable=not (progress and primary), desc="train policy",
               unit="step")

    def metrics_out():
        return run.metrics(clock.rate, int(trainer.mesh.size), time.perf_counter() - t_start)

    while step < end:
        next_eval = min((step // cfg.eval_every + 1) * cfg.eval_every, cfg.num_steps)
        n = min(cfg.steps_per_call, next_eval - step, end - step)
        t0 = time.perf_counter()
        state, losses = trainer.run(state, data, n)
        losses = np.asarray(losses)  # syncs
        dt = time.perf_counter() - t0
        clock.add(n, dt)
        step += n
        run.window.append(losses)
        bar.update(n)
        bar.set_postfix(loss=f"{losses.mean():.4f}", sps=f"{n / dt:.1f}")
        if step == next_eval:
            val = run.evaluated(state, step, trainer.val_loss(state, data) if run.has_val else None)
            if run.saved_step == step:  # metrics.json follows the checkpoints it names
                run.write(metrics_out(), out_dir / "metrics.json", "metrics")
            bar.set_postfix(loss=f"{run.history['train_loss'][-1]:.4f}", val=f"{val:.4f}", sps=f"{n / dt:.1f}")
    run.finish(state, step)
    bar.close()
    metrics = metrics_out()
    run.write(metrics, out_dir / "metrics.json", "metrics")
    return metrics
