"""Diffusion-policy training steps: TrainState, on-device batch sampling, data-parallel jitted
steps and validation (the `Trainer`); the loop is `policy.loop`, checkpoints `policy.checkpoint`."""

from __future__ import annotations

import json
import math
from typing import Any

import flax.struct
import jax
import jax.numpy as jnp
import numpy as np
import optax
from jax.sharding import Mesh, NamedSharding
from jax.sharding import PartitionSpec as P

from opgen_jax.errors import ConfigError, DatasetError
from opgen_jax.policy.config import PolicyConfig
from opgen_jax.policy.data import center_crop, colour_jitter, random_crop, to_unit_range
from opgen_jax.policy.diffusion import NoiseSchedule, ema_decay, q_sample
from opgen_jax.policy.model import make_net

__all__ = [
    "TrainState",
    "DeviceData",
    "Trainer",
    "get_trainer",
    "init_params",
    "make_optimizer",
    "split_episodes",
]


@flax.struct.dataclass
class TrainState:
    """Everything a training run needs to continue exactly: the RNG key drives batch sampling,
    crops and noise, so saving it with the step saves the data order too.

    Attributes:
      step: () int32 optimiser steps done.
      params, ema_params: network parameters and their EMA.
      opt_state: optax state.
      key: (2,) uint32 PRNG key for the next step.
      val_key: (2,) uint32 fixed key of the validation loss.
      tx: the optimiser (static).
    """

    step: jax.Array
    params: Any
    ema_params: Any
    opt_state: Any
    key: jax.Array
    val_key: jax.Array
    tx: optax.GradientTransformation = flax.struct.field(pytree_node=False)


@flax.struct.dataclass
class DeviceData:
    """The whole dataset in device memory plus the split.

    Attributes:
      img: (K, H, W, 3) uint8.
      action: (K, T, D) float32 normalised to [-1, 1].
      train_idx: (N_train,) int32 sample indices; train_p: (N_train,) float32 sampling probabilities.
      val_idx: (N_val_chunks, B) int32 fixed validation samples; val_mask: same, float32 (0 = padding).
    """

    img: jax.Array
    action: jax.Array
    train_idx: jax.Array
    train_p: jax.Array
    val_idx: jax.Array
    val_mask: jax.Array


def make_optimizer(cfg: PolicyConfig, mu_dtype=None) -> optax.GradientTransformation:
    """AdamW with linear warm-up and cosine decay to 0 over `num_steps` (diffusers' cosine schedule);
    `mu_dtype` (None: the parameters' dtype) is optax's dtype of the first moment (a benchmark probe)."""
    warmup = min(cfg.warmup_steps, max(cfg.num_steps - 1, 0))
    sched = optax.warmup_cosine_decay_schedule(0.0, cfg.lr, warmup, max(cfg.num_steps, warmup + 1), 0.0)
    return optax.adamw(sched, b1=cfg.adam_b1, b2=cfg.adam_b2, eps=cfg.adam_eps,
                       weight_decay=cfg.weight_decay, mu_dtype=mu_dtype)


def _raw_key(key) -> jax.Array:
    key = jnp.asarray(key)
    if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        key = jax.random.key_data(key)
    return key


def split_episodes(episode_ends: np.ndarray, val_fraction: float, key) -> tuple[np.ndarray, np.ndarray]:
    """Splits samples into train / validation by whole episodes.

    Args:
      episode_ends: (E,) cumulative ends.
      val_fraction: fraction of episodes for validation; at least one when > 0 and E > 1.
      key: PRNG key choosing the validation episodes.

    Returns:
      (train sample indices, val sample indices), int64; val is empty when E == 1 or fraction 0.
    """
    n_ep = len(episode_ends)
    n_val = 0 if (val_fraction <= 0 or n_ep < 2) else min(n_ep - 1, max(1, round(n_ep * val_fraction)))
    perm = np.asarray(jax.random.permutation(key, n_ep))
    is_val_ep = np.zeros(n_ep, bool)
    is_val_ep[perm[:n_val]] = True
    starts = np.concatenate([[0], episode_ends[:-1]])
    ep_of = np.repeat(np.arange(n_ep), episode_ends - starts)
    return np.nonzero(~is_val_ep[ep_of])[0], np.nonzero(is_val_ep[ep_of])[0]


def init_params(module, key, *example_args) -> Any:
    """PyTorch-default initialisation (what diffusion_policy trains from): every kernel and bias
    ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in)), GroupNorm scale 1 and bias 0.

    Hand-written rather than flax's per-layer initialisers because all values come from ONE
    uniform draw: XLA:CPU compiles each distinct-shape threefry call slowly (seconds each), which
    made a ResNet18's init take half a minute on CPU.

    Args:
      module: a flax linen module.
      key: PRNG key.
      example_args: inputs of `module.init` (arrays or ShapeDtypeStructs).

    Returns:
      The variables pytree, as `module.init` would return.
    """
    shapes = jax.eval_shape(module.init, jax.random.PRNGKey(0), *example_args)
    leaves, treedef = jax.tree_util.tree_flatten_with_path(shapes)
    sizes = [int(np.prod(x.shape)) for _, x in leaves]
    u = jax.random.uniform(key, (sum(sizes),), jnp.float32, -1.0, 1.0)
    def key_of(entry) -> str:
        return str(getattr(entry, "key", entry))

    # A bias draws with its sibling kernel's fan-in, as PyTorch's Conv/Linear reset_parameters.
    fan_in = {tuple(map(key_of, p[:-1])): int(np.prod(x.shape[:-1]))
              for p, x in leaves if key_of(p[-1]) == "kernel"}
    out, start = [], 0
    for (path, x), n in zip(leaves, sizes, strict=True):
        name, parent = key_of(path[-1]), tuple(map(key_of, path[:-1]))
        if parent[-1].startswith("gn") or parent[-1].startswith("GroupNorm"):
            val = jnp.ones(x.shape) if name == "scale" else jnp.zeros(x.shape)
        else:
            val = u[start:start + n].reshape(x.shape) / np.sqrt(max(1, fan_in.get(parent, 1)))
        out.append(val.astype(x.dtype))
        start += n
    return jax.tree_util.tree_unflatten(treedef, out)


def _resolve_devices(cfg: PolicyConfig, devices=None) -> list:
    if devices is not None:
        return list(devices)
    if jax.process_count() > 1:  # joined through opgen_jax.distributed: every device of every process
        if cfg.num_devices:
            raise ConfigError(f"policy.num_devices={cfg.num_devices}: a multi-process run trains on every device "
                              f"of its {jax.process_count()} processes; leave it at 0")
        return jax.devices()
    devices = jax.local_devices()
    if cfg.num_devices:
        if cfg.num_devices > len(devices):
            raise ConfigError(f"policy.num_devices={cfg.num_devices}, but only {len(devices)} local devices")
        devices = devices[: cfg.num_devices]
    return devices



def run_steps(fused, step, state, data, n: int):
    """`n` training steps: one call of `fused(state, data, n)` (a jitted lax.scan) where given,
    else `step(state, data)` dispatched `n` times (XLA:CPU, see `Trainer`). Returns (state,
    losses stacked on a leading step axis)."""
    if fused is not None:
        return fused(state, data, n)
    losses = []
    for _ in range(n):
        state, loss = step(state, data)
        losses.append(loss)
    return state, jnp.stack(losses)

class Trainer:
    """Holds the network, schedule, optimiser and mesh; exposes jitted init / run / val functions.

    Args:
      cfg: the policy config.
      devices: devices for data parallelism (default: the first `cfg.num_devices`, or all local).
    """

    def __init__(self, cfg: PolicyConfig, devices=None):
        self.cfg = cfg
        self.net = make_net(cfg)
        self.schedule = NoiseSchedule(cfg.num_train_timesteps)
        self.tx = make_optimizer(cfg)
        devices = _resolve_devices(cfg, devices)
        self.mesh = Mesh(np.asarray(devices), ("data",))
        n_dev = len(devices)
        if cfg.batch_size % n_dev:
            raise ConfigError(f"policy.batch_size={cfg.batch_size} must be divisible by the {n_dev} devices")
        self.replicated = NamedSharding(self.mesh, P())
        self.batch_sharded = NamedSharding(self.mesh, P("data"))
        # Outputs replicated (as the inputs): with several processes every one can read them.
        self._run = jax.jit(self._run_steps, static_argnums=2, donate_argnums=0, out_shardings=self.replicated)
        self._step = jax.jit(self.train_step, donate_argnums=0, out_shardings=self.replicated)
        # XLA:CPU runs the convolutions inside a while loop (lax.scan) about 4x slower than the same
        # step jitted on its own (measured: 480 vs 115 ms per step at batch 32), so on CPU the steps
        # are dispatched one by one; accelerators fuse them into one scan.
        self._fuse = devices[0].platform != "cpu"
        self._val = jax.jit(self._val_loss, out_shardings=self.replicated)
        self._init = None

    def _replicate(self, tree):
        """Every leaf replicated over the mesh. A host value is handed to each process's devices
        (`make_array_from_callback`, which also works when the mesh spans several processes,
        where `device_put` of a host array cannot); leaves already replicated are kept.

        Every leaf comes out with exactly `self.replicated`, the sharding the jitted steps return:
        a leaf on a merely equivalent sharding (a fresh key's SingleDeviceSharding) would make
        the second call of a step compile the program again (measured on the CPU: the step's
        cache held two executables after two calls)."""
        def put(x):
            if isinstance(x, jax.Array) and (x.sharding == self.replicated or (
                    not x.is_fully_addressable and x.sharding.is_equivalent_to(self.replicated, x.ndim))):
                return x
            host = np.asarray(x)
            return jax.make_array_from_callback(host.shape, self.replicated, lambda idx: host[idx])

        return jax.tree.map(put, tree)

    # ---- state ------------------------------------------------------------------------------

    def init_state(self, key) -> TrainState:
        """Fresh parameters (float32), EMA = params, optimiser state; replicated over the mesh."""
        return self._replicate(self._fresh_state(key))

    def _fresh_state(self, key) -> TrainState:
        cfg = self.cfg
        k_init, k_train, k_val = jax.random.split(_raw_key(key), 3)

        def init(k_init):
            img = jnp.zeros((1, cfg.input_size, cfg.input_size, 3), jnp.float32)
            act = jnp.zeros((1, cfg.pred_horizon, cfg.action_dim), jnp.float32)
            params = init_params(self.net, k_init, img, act, jnp.zeros((1,), jnp.int32))
            return params, self.tx.init(params)

        if self._init is None:  # one compiled initialiser per Trainer (a group initialises M models)
            self._init = jax.jit(init, out_shardings=self.replicated)
        params, opt_state = self._init(k_init)
        # A separate EMA buffer: the run step donates the state, and one buffer can't be donated twice.
        ema = jax.tree.map(lambda x: jnp.array(x, copy=True), params)
        return TrainState(jnp.zeros((), jnp.int32), params, ema, opt_state, k_train, k_val, self.tx)

    def abstract_state(self) -> TrainState:
        """Shapes, dtypes and shardings of a TrainState, for restoring a checkpoint."""
        state = jax.eval_shape(self._fresh_state, jax.random.PRNGKey(0))
        return jax.tree.map(lambda x: jax.ShapeDtypeStruct(x.shape, x.dtype, sharding=self.replicated), state)

    def device_data(self, img: np.ndarray, action_norm: np.ndarray, train_idx: np.ndarray,
                    weight: np.ndarray, val_idx: np.ndarray) -> DeviceData:
        """Uploads the dataset (replicated) and the split; `weight` is (K,) over all samples."""
        return self._replicate(self.host_data(img, action_norm, train_idx, weight, val_idx))

    def host_data(self, img: np.ndarray, action_norm: np.ndarray, train_idx: np.ndarray,
                  weight: np.ndarray, val_idx: np.ndarray) -> DeviceData:
        """`device_data` in host (numpy) arrays: sampling probabilities and validation chunks.

        Raises:
          DatasetError: an empty training split, or zero weight on all of it.
        """
        cfg = self.cfg
        if len(train_idx) == 0:
            raise DatasetError("the training split is empty; lower policy.val_fraction")
        p = np.asarray(weight, np.float64)[train_idx]
        if not p.sum() > 0:
            raise DatasetError("data/weight is zero on every training sample")
        if len(val_idx) > cfg.val_max_samples:
            # A fixed, evenly spread subset keeps validation cheap and identical at every evaluation.
            val_idx = val_idx[np.linspace(0, len(val_idx) - 1, cfg.val_max_samples).round().astype(np.int64)]
        b = cfg.batch_size
        n_chunks = max(1, math.ceil(len(val_idx) / b))
        vi = np.zeros(n_chunks * b, np.int32)
        vm = np.zeros(n_chunks * b, np.float32)
        vi[: len(val_idx)] = val_idx
        vm[: len(val_idx)] = 1.0
        data = DeviceData(
            img=np.asarray(img, np.uint8), action=np.asarray(action_norm, np.float32),
            train_idx=np.asarray(train_idx, np.int32), train_p=np.asarray(p / p.sum(), np.float32),
            val_idx=vi.reshape(n_chunks, b), val_mask=vm.reshape(n_chunks, b),
        )
        return data

    # ---- steps ------------------------------------------------------------------------------

    def _per_sample_loss(self, params, img_u8, act, key, train: bool):
        cfg = self.cfg
        b = act.shape[0]
        k_crop, k_noise, k_t = jax.random.split(key, 3)
        if cfg.input_size == img_u8.shape[1]:
            img = img_u8  # no crop (`crop_size=0`, the default): no gather in the step
        elif train:
            img = jax.vmap(random_crop, in_axes=(0, 0, None))(img_u8, jax.random.split(k_crop, b), cfg.input_size)
        else:
            img = jax.vmap(center_crop, in_axes=(0, None))(img_u8, cfg.input_size)
        if train and cfg.colour_jitter > 0:
            img01 = img.astype(jnp.float32) / 255.0
            img = jax.vmap(colour_jitter, in_axes=(0, 0, None))(img01, jax.random.split(jax.random.fold_in(key, 3), b),
                                                                     cfg.colour_jitter)
            img = img * 2.0 - 1.0
        else:
            img = to_unit_range(img)
        noise = jax.random.normal(k_noise, act.shape, jnp.float32)
        t = jax.random.randint(k_t, (b,), 0, cfg.num_train_timesteps)
        noisy = q_sample(self.schedule, act, noise, t)
        pred = self.net.apply(params, img, noisy, t)
        return jnp.mean(jnp.square(pred - noise), axis=(1, 2))

    def _shard_batch(self, x):
        return jax.lax.with_sharding_constraint(x, self.batch_sharded)

    def train_step(self, state: TrainState, data: DeviceData) -> tuple[TrainState, jax.Array]:
        """One AdamW + EMA step on a batch drawn on the device with the dataset's weights."""
        cfg = self.cfg
        key, k_idx, k_loss = jax.random.split(state.key, 3)
        j = jax.random.choice(k_idx, data.train_idx.shape[0], (cfg.batch_size,), p=data.train_p)
        idx = data.train_idx[j]
        img = self._shard_batch(data.img[idx])
        act = self._shard_batch(data.action[idx])

        def loss_fn(params):
            return jnp.mean(self._per_sample_loss(params, img, act, k_loss, train=True))

        loss, grads = jax.value_and_grad(loss_fn)(state.params)
        updates, opt_state = state.tx.update(grads, state.opt_state, state.params)
        params = optax.apply_updates(state.params, updates)
        if cfg.use_ema:
            d = ema_decay(state.step, power=cfg.ema_power, max_decay=cfg.ema_max_decay,
                          min_decay=cfg.ema_min_decay, inv_gamma=cfg.ema_inv_gamma,
                          update_after_step=cfg.ema_update_after_step)
            ema = jax.tree.map(lambda e, p: d * e + (1.0 - d) * p, state.ema_params, params)
        else:
            ema = params
        new = state.replace(step=state.step + 1, params=params, ema_params=ema, opt_state=opt_state, key=key)
        return new, loss

    def _run_steps(self, state, data, n: int):
        return jax.lax.scan(lambda s, _: self.train_step(s, data), state, None, length=n)

    def run(self, state: TrainState, data: DeviceData, n: int) -> tuple[TrainState, jax.Array]:
        """`n` training steps (one jitted lax.scan on accelerators; `state` is donated). Returns (state, (n,) losses)."""
        with self.mesh:
            return run_steps(self._run if self._fuse else None, self._step, state, data, n)

    def _val_loss(self, params, data: DeviceData, key):
        def chunk(args):
            i, idx, mask = args
            img = self._shard_batch(data.img[idx])
            act = self._shard_batch(data.action[idx])
            per = self._per_sample_loss(params, img, act, jax.random.fold_in(key, i), train=False)
            return jnp.sum(per * mask)

        n = data.val_idx.shape[0]
        sums = jax.lax.map(chunk, (jnp.arange(n), data.val_idx, data.val_mask))
        return jnp.sum(sums) / jnp.maximum(jnp.sum(data.val_mask), 1.0)

    def val_loss(self, state: TrainState, data: DeviceData) -> float:
        """Mean denoising loss of the EMA weights on the fixed validation set with the fixed key."""
        with self.mesh:
            return float(self._val(state.ema_params, data, state.val_key))


_TRAINERS: dict = {}

# Options the Trainer never reads (the loop's schedule of evaluations, writes and dispatch): runs
# that differ only in them share one Trainer, so e.g. another checkpoint_every does not compile
# the same step again (~30 s on the CPU for the tests' tiny network).
_LOOP_ONLY_FIELDS = frozenset({"eval_every", "checkpoint_every", "steps_per_call", "group"})


def get_trainer(cfg: PolicyConfig, devices=None) -> Trainer:
    """A Trainer per (config, devices), reused so repeated runs in one process skip recompiling."""
    ids = tuple(d.id for d in _resolve_devices(cfg, devices))
    key_cfg = {k: v for k, v in cfg.to_dict().items() if k not in _LOOP_ONLY_FIELDS}
    k = (json.dumps(key_cfg, sort_keys=True), ids)
    if k not in _TRAINERS:
        _TRAINERS.clear()  # keep at most one: each holds compiled executables
        _TRAINERS[k] = Trainer(cfg, devices)
    return _TRAINERS[k]
