"""Grouped training: M diffusion policies in one jitted program (a vmapped step over a leading
model axis), each with its own dataset, split, normalisation, checkpoints and metrics.json."""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from opgen_jax.errors import ConfigError
from opgen_jax.policy.checkpoint import CONFIG_FILE
from opgen_jax.policy.config import PolicyConfig
from opgen_jax.policy.loop import NOT_TRAINING_FIELDS, ModelRun, _Clock
from opgen_jax.policy.trainer import DeviceData, Trainer, TrainState, run_steps

__all__ = ["FORMULATIONS", "GroupTrainer", "group_key", "partition", "stack_data", "train_group"]


def group_key(cfg: PolicyConfig) -> str:
    """The part of a config that models of one group must share: every option except those that
    change neither numbers nor files (`NOT_TRAINING_FIELDS`). Shapes (image/crop size, horizon,
    widths, batch) and the schedule (num_steps, eval_every, lr, EMA, ...) all enter: the group
    runs one program with one step count, and its optimiser is one static transformation."""
    return json.dumps({k: v for k, v in cfg.to_dict().items() if k not in NOT_TRAINING_FIELDS}, sort_keys=True)


def partition(cfgs: Sequence[PolicyConfig], max_size: int = 0) -> list[list[int]]:
    """Partitions jobs into trainable groups.

    Args:
      cfgs: the jobs' policy configs.
      max_size: largest group (0 = unbounded); a larger set of compatible jobs is cut into
        consecutive groups of at most this many.

    Returns:
      Lists of indices into `cfgs`, in order of first appearance, each sharing one `group_key`.
    """
    groups: dict[str, list[list[int]]] = {}
    for i, c in enumerate(cfgs):
        chunks = groups.setdefault(group_key(c), [[]])
        if max_size and len(chunks[-1]) >= max_size:
            chunks.append([])
        chunks[-1].append(i)
    return sorted((g for chunks in groups.values() for g in chunks), key=lambda g: g[0])


def _stack(trees):
    return jax.tree.map(lambda *xs: jnp.stack(xs), *trees)


def _take(tree, i: int):
    return jax.tree.map(lambda x: x[i], tree)


def stack_data(hosts: Sequence[DeviceData]) -> DeviceData:
    """Stacks host DeviceData of M models on a leading axis, padding each to the largest: padded
    samples get sampling probability 0 and padded validation slots mask 0, so a model's batches
    and validation loss are those of its lone run."""
    def pad(x, n, value=0):
        x = np.asarray(x)
        return np.concatenate([x, np.full((n - len(x), *x.shape[1:]), value, x.dtype)]) if len(x) < n else x

    k = max(len(h.img) for h in hosts)
    n = max(len(h.train_idx) for h in hosts)
    c = max(len(h.val_idx) for h in hosts)
    return DeviceData(
        img=np.stack([pad(h.img, k) for h in hosts]), action=np.stack([pad(h.action, k) for h in hosts]),
        train_idx=np.stack([pad(h.train_idx, n) for h in hosts]),
        train_p=np.stack([pad(h.train_p, n) for h in hosts]),
        val_idx=np.stack([pad(h.val_idx, c) for h in hosts]), val_mask=np.stack([pad(h.val_mask, c) for h in hosts]),
    )


FORMULATIONS = ("vmap", "loop")


class GroupTrainer:
    """The lone Trainer's step over a leading model axis of the state and the data.

    Args:
      cfg: the shared policy config.
      device: the one device the group trains on (default the first local device).
      formulation: "vmap" (default): `jax.vmap` of the step, so each convolution of the M models
        is one batched (grouped) convolution; "loop": the M steps written one after another in
        the same program (ordinary convolutions, one kernel per model; XLA still fuses and
        schedules them as one program). Which is faster is the GPU's call (cuDNN's grouped
        convolutions are not always its fastest); opgen_jax/bench/policy_bench.py times both.
    """

    def __init__(self, cfg: PolicyConfig, device=None, formulation: str = "vmap"):
        device = device if device is not None else jax.local_devices()[0]
        if formulation not in FORMULATIONS:
            raise ConfigError(f"formulation={formulation!r}: expected one of {FORMULATIONS}")
        self.lone = Trainer(cfg, [device])
        self.formulation = formulation
        if formulation == "vmap":
            step = jax.vmap(self.lone.train_step)
        else:
            def step(state, data):
                m = state.step.shape[0]
                outs = [self.lone.train_step(_take(state, i), _take(data, i)) for i in range(m)]
                return _stack([o[0] for o in outs]), jnp.stack([o[1] for o in outs])
        # outputs on the inputs' sharding, so that the second call finds the first's executable
        rep = self.lone.replicated
        self._step = jax.jit(step, donate_argnums=0, out_shardings=rep)
        self._run = jax.jit(lambda s, d, n: jax.lax.scan(lambda s, _: step(s, d), s, None, length=n),
                            static_argnums=2, donate_argnums=0, out_shardings=rep)
        self._val = jax.jit(jax.vmap(self.lone._val_loss), out_shardings=rep)
        self._unstack: dict = {}  # model count -> jitted unstack
        self._fuse = self.lone._fuse  # one lax.scan on accelerators, step by step on CPU (see Trainer)

    def put(self, tree):
        return self.lone._replicate(tree)

    def run(self, state: TrainState, data: DeviceData, n: int) -> tuple[TrainState, jax.Array]:
        """`n` steps of every model (`state` is donated). Returns (state, (n, M) losses)."""
        with self.lone.mesh:
            return run_steps(self._run if self._fuse else None, self._step, state, data, n)

    def unstack(self, state: TrainState) -> list[TrainState]:
        """The M models' states, each as a lone run's, in one dispatch: the eager per-leaf slices
        (`_take` of each model) cost one launch per leaf and model, at every evaluation."""
        m = int(state.step.shape[0])
        if m not in self._unstack:
            self._unstack[m] = jax.jit(lambda s: [_take(s, i) for i in range(m)], out_shardings=self.lone.replicated)
        with self.lone.mesh:
            return self._unstack[m](state)

    def val_loss(self, state: TrainState, data: DeviceData) -> np.ndarray:
        """(M,) validation losses of the EMA weights (as `Trainer.val_loss`, per model)."""
        with self.lone.mesh:
            return np.asarray(self._val(state.ema_params, data, state.val_key))


_GROUPS: dict = {}


def _group_trainer(cfg: PolicyConfig, device, formulation: str) -> GroupTrainer:
    k = (group_key(cfg), device.id, formulation)
    if k not in _GROUPS:
        _GROUPS.clear()  # keep at most one: each holds compiled executables
        _GROUPS[k] = GroupTrainer(cfg, device, formulation)
    return _GROUPS[k]


def _resume_step(out_dir: Path) -> int:
    """The step a resumed run would continue from (0 when it would start afresh)."""
    import orbax.checkpoint as ocp

    latest = (Path(out_dir) / "checkpoints" / "latest").absolute()
    if not ((Path(out_dir) / CONFIG_FILE).is_file() and latest.is_dir()):
        return 0
    with ocp.CheckpointManager(latest) as mgr:
        return mgr.latest_step() or 0


def train_group(
    dataset_paths: Sequence,
    out_dirs: Sequence,
    cfgs: Sequence[PolicyConfig],
    keys: Sequence,
    *,
    progress: bool = True,
    resume: bool = True,
    stop_after: int | None = None,
    device=None,
    formulation: str = "vmap",
) -> list[dict]:
    """Trains M policies together, one vmapped step on one device; each out_dir gets what
    `train_policy(dataset_paths[i], out_dirs[i], cfgs[i], keys[i])` writes, with the same numbers
    (to float tolerance: the batched convolutions sum in another order).

    A killed group resumes from each model's latest checkpoint; models left at different steps
    (a kill between their saves) are first brought level, the laggards trained as a smaller group.

    Args:
      dataset_paths, out_dirs, cfgs, keys: one per model; every cfg must share `group_key`
        (split the jobs with `partition` first).
      progress, resume, stop_after: as `train_policy`, for every model.
      device: the device (default the first local one).
      formulation: `GroupTrainer`'s "vmap" (default) or "loop".

    Returns:
      Each model's metrics, as `train_policy` returns them (steps_per_s: steps of each model per
      second, so the group's model-steps/s is M times it).

    Raises:
      ConfigError: configs of different groups, mismatched argument lengths, several processes.
      DatasetError, CheckpointError: as `train_policy`, naming the model's paths.
    """
    from tqdm.auto import tqdm

    t_start = time.perf_counter()
    m = len(cfgs)
    if not (len(dataset_paths) == len(out_dirs) == len(keys) == m) or m == 0:
        raise ConfigError(f"train_group: {len(dataset_paths)} datasets, {len(out_dirs)} out_dirs, {m} configs and "
                          f"{len(keys)} keys; give one of each per model (at least one model)")
    if len(partition(cfgs)) > 1:
        raise ConfigError("train_group: the configs differ in options that change the training program "
                          f"({_differing(cfgs)}); split the jobs with opgen_jax.policy.group.partition")
    if len({str(Path(o).absolute()) for o in out_dirs}) < m:
        raise ConfigError("train_group: two models share an out_dir; give each its own policy folder")
    if jax.process_count() > 1:
        raise ConfigError("train_group trains on one device of one process; several processes train one policy "
                          "(opgen train without policy.group)")
    cfg = cfgs[0]
    out_dirs = [Path(o) for o in out_dirs]
    end = cfg.num_steps if stop_after is None else min(cfg.num_steps, stop_after)
    if resume:
        steps = [min(_resume_step(o), end) for o in out_dirs]
        lag = [i for i, s in enumerate(steps) if s < max(steps)]
        if lag:  # a kill between the models' saves: bring the laggards level first
            train_group([dataset_paths[i] for i in lag], [out_dirs[i] for i in lag], [cfgs[i] for i in lag],
                        [keys[i] for i in lag], progress=progress, stop_after=max(steps), device=device,
                        formulation=formulation)

    gt = _group_trainer(cfg, device if device is not None else jax.local_devices()[0], formulation)
    runs = [ModelRun(p, o, c, k, gt.lone, resume=resume) for p, o, c, k in zip(dataset_paths, out_dirs, cfgs, keys,
                                                                                 strict=True)]
    steps = {int(r.state.step) for r in runs}
    if len(steps) > 1 and min(steps) < end:
        raise AssertionError(f"models of a group at different steps {sorted(steps)}")  # levelled above
    step = min(steps)
    state = gt.put(_stack([r.state for r in runs]))
    for r in runs:
        r.state = None
    data = gt.put(stack_data([r.host for r in runs]))
    has_val = np.array([r.has_val for r in runs])

    clock = _Clock()
    bar = tqdm(total=cfg.num_steps, initial=step, disable=not progress, desc=f"train {m} policies", unit="step")

    def metrics_out(r: ModelRun) -> dict:
        return r.metrics(clock.rate, 1, time.perf_counter() - t_start)

    parts, parts_step = None, -1  # the models' states split at parts_step (GroupTrainer.unstack)
    while step < end:
        next_eval = min((step // cfg.eval_every + 1) * cfg.eval_every, cfg.num_steps)
        n = min(cfg.steps_per_call, next_eval - step, end - step)
        t0 = time.perf_counter()
        state, losses = gt.run(state, data, n)
        losses = np.asarray(losses)  # (n, M); syncs
        dt = time.perf_counter() - t0
        clock.add(n, dt)
        step += n
        for i, r in enumerate(runs):
            r.window.append(losses[:, i])
        bar.update(n)
        bar.set_postfix(loss=f"{losses.mean():.4f}", sps=f"{n / dt:.1f}")
        if step == next_eval:
            vals = gt.val_loss(state, data) if has_val.any() else np.zeros(m)
            parts, parts_step = gt.unstack(state), step
            for i, r in enumerate(runs):
                r.evaluated(parts[i], step, vals[i] if r.has_val else None)
                if r.saved_step == step:  # metrics.json follows the checkpoints it names
                    r.write(metrics_out(r), r.out_dir / "metrics.json", "metrics")
    out = []
    if parts_step != step:  # no evaluation at the last step (stop_after, or nothing left to train)
        parts = gt.unstack(state)
    for i, r in enumerate(runs):
        r.finish(parts[i], int(state.step[i]))  # a model resumed past stop_after keeps its step
        metrics = metrics_out(r)
        r.write(metrics, r.out_dir / "metrics.json", "metrics")
        out.append(metrics)
    bar.close()
    return out


def _differing(cfgs: Sequence[PolicyConfig]) -> str:
    dicts = [c.to_dict() for c in cfgs]
    keys = sorted(k for k in dicts[0] if k not in NOT_TRAINING_FIELDS and len({json.dumps(d[k]) for d in dicts}) > 1)
    return ", ".join(f"policy.{k}" for k in keys)
