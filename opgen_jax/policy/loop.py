"""The training run `train_policy`: dataset upload, resume, evaluation, checkpoints, metrics."""

from __future__ import annotations

import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from opgen_jax.augment.dataset import AugmentedDataset, load_dataset
from opgen_jax.distributed import is_primary
from opgen_jax.errors import CheckpointError, DatasetError
from opgen_jax.io import write_json
from opgen_jax.policy.checkpoint import _FORMAT, CONFIG_FILE, _managers, _save, restore_checkpoint
from opgen_jax.policy.config import PolicyConfig
from opgen_jax.policy.data import Normalizer
from opgen_jax.policy.trainer import _raw_key, get_trainer, split_episodes

__all__ = ["train_policy"]


def _check_dataset(ds: AugmentedDataset, cfg: PolicyConfig, where) -> None:
    s = cfg.image_size
    if ds.img.shape[1:] != (s, s, 3):
        raise DatasetError(f"{where}: data/img has shape {ds.img.shape}, expected (K, {s}, {s}, 3) "
                           f"for policy.image_size={s}")
    want = (cfg.pred_horizon, cfg.action_dim)
    if ds.action.shape[1:] != want:
        raise DatasetError(f"{where}: data/action has shape {ds.action.shape}, expected (K, {want[0]}, "
                           f"{want[1]}) for policy.pred_horizon={want[0]}, action_dim={want[1]}")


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

    def write(obj, path):
        if primary:
            write_json(obj, path)

    ds = load_dataset(dataset_path)
    _check_dataset(ds, cfg, dataset_path)
    stats = {k: v.tolist() for k, v in ds.stats.items()}
    saved = {"format": _FORMAT, "policy": cfg.to_dict(), "action_stats": stats}

    key = _raw_key(key)
    k_state, k_split = jax.random.split(key)
    trainer = get_trainer(cfg, devices)
    latest_dir = out_dir / "checkpoints" / "latest"
    state = None
    history = {"train_loss": [], "val_loss": [], "eval_steps": [], "best_val_loss": None, "best_step": None}
    if resume and (out_dir / CONFIG_FILE).is_file() and latest_dir.is_dir():
        old = json.loads((out_dir / CONFIG_FILE).read_text())
        ignore = {"steps_per_call", "num_devices"}
        old_cfg = {k: v for k, v in old.get("policy", {}).items() if k not in ignore}
        new_cfg = {k: v for k, v in saved["policy"].items() if k not in ignore}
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

            if ocp.CheckpointManager(latest_dir.absolute()).latest_step() is not None:
                raise
            # killed before the first save completed (the folder holds at most orbax
            # temporaries): start afresh
            import shutil

            for d in (latest_dir, out_dir / "checkpoints" / "best"):
                shutil.rmtree(d, ignore_errors=True)
            state = None
    if state is None:
        state = trainer.init_state(k_state)
        history = {"train_loss": [], "val_loss": [], "eval_steps": [], "best_val_loss": None,
                   "best_step": None}
    write(saved, out_dir / CONFIG_FILE)

    train_idx, val_idx = split_episodes(ds.episode_ends, cfg.val_fraction, k_split)
    norm = Normalizer.from_min_max(ds.stats["min"], ds.stats["max"])
    action_norm = np.asarray(norm.normalize(jnp.asarray(ds.action)))
    data = trainer.device_data(ds.img, action_norm, train_idx, ds.weight, val_idx)
    has_val = len(val_idx) > 0
    mgr_latest, mgr_best = _managers(out_dir)

    step = int(state.step)
    end = cfg.num_steps if stop_after is None else min(cfg.num_steps, stop_after)
    # Losses since the last evaluation; saved with a mid-window checkpoint so resume stays exact.
    window: list[np.ndarray] = [np.asarray(history.pop("window", []), np.float32)]
    timed_steps, timed_s, first_call = 0, 0.0, True
    bar = tqdm(total=cfg.num_steps, initial=step, disable=not (progress and primary), desc="train policy",
               unit="step")

    def metrics_out():
        return {**history, "steps_per_s": (timed_steps / timed_s) if timed_s > 0 else None,
                "num_train": int(len(train_idx)), "num_val": int(len(val_idx)),
                "num_devices": int(trainer.mesh.size), "wall_s": time.perf_counter() - t_start}

    while step < end:
        next_eval = min((step // cfg.eval_every + 1) * cfg.eval_every, cfg.num_steps)
        n = min(cfg.steps_per_call, next_eval - step, end - step)
        t0 = time.perf_counter()
        state, losses = trainer.run(state, data, n)
        losses = np.asarray(losses)  # syncs
        dt = time.perf_counter() - t0
        if first_call:
            first_call = False  # compile time is not steady-state speed
        else:
            timed_steps += n
            timed_s += dt
        step += n
        window.append(losses)
        bar.update(n)
        bar.set_postfix(loss=f"{losses.mean():.4f}", sps=f"{n / dt:.1f}")
        if step == next_eval:
            train_loss = float(np.concatenate(window).mean())
            window = []
            val = trainer.val_loss(state, data) if has_val else train_loss
            history["train_loss"].append(train_loss)
            history["val_loss"].append(val)
            history["eval_steps"].append(step)
            improved = history["best_val_loss"] is None or val < history["best_val_loss"]
            if improved:
                history["best_val_loss"], history["best_step"] = val, step
            _save(mgr_latest, state, history)
            if improved:
                _save(mgr_best, state, history)
            write(metrics_out(), out_dir / "metrics.json")
            bar.set_postfix(loss=f"{train_loss:.4f}", val=f"{val:.4f}", sps=f"{n / dt:.1f}")
    if step < cfg.num_steps and history["eval_steps"][-1:] != [step]:
        _save(mgr_latest, state, {**history, "window": np.concatenate(window).tolist()})
    bar.close()
    mgr_latest.close()
    mgr_best.close()
    metrics = metrics_out()
    write(metrics, out_dir / "metrics.json")
    return metrics
