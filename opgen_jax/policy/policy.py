"""A trained diffusion policy for batched inference: `Policy.load(dir).act(images, key)`."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding
from jax.sharding import PartitionSpec as P

from opgen_jax.errors import CheckpointError
from opgen_jax.policy.config import PolicyConfig
from opgen_jax.policy.data import Normalizer, center_crop, to_unit_range
from opgen_jax.policy.diffusion import NoiseSchedule, ddim_sample
from opgen_jax.policy.model import make_net

__all__ = ["Policy"]


class Policy:
    """Image -> action-chunk policy: centre crop, ResNet18-GN features, DDIM over the U-Net.

    Args:
      cfg: the config the parameters were trained with.
      params: network parameters (the EMA weights of a run).
      action_stats: {"min": (D,), "max": (D,)} of the training actions.
      devices: the batch of every `act` call is split over these (data parallel: parameters
        replicated, images and noise sharded along the batch); default all local devices, so the
        evaluation's rollouts spread over the GPUs of a host. The result does not depend on them.
    """

    def __init__(self, cfg: PolicyConfig, params: Any, action_stats: dict, devices=None):
        self.cfg = cfg
        self.devices = list(jax.local_devices() if devices is None else devices)
        if not self.devices:
            raise ValueError("Policy: devices is empty")
        self._mesh = Mesh(np.asarray(self.devices), ("data",))
        self._replicated = NamedSharding(self._mesh, P())
        self._batch = NamedSharding(self._mesh, P("data"))
        self.params = jax.device_put(params, self._replicated)
        self.action_stats = {k: np.asarray(v, np.float32) for k, v in action_stats.items()}
        self.normalizer = Normalizer.from_min_max(self.action_stats["min"], self.action_stats["max"])
        self._net = make_net(cfg)
        self._schedule = NoiseSchedule(cfg.num_train_timesteps)
        self._act = jax.jit(self._act_impl)

    @classmethod
    def load(cls, directory: str | os.PathLike, which: str = "best") -> Policy:
        """Loads a policy folder written by `train_policy`.

        Args:
          directory: the folder holding `config.json` and `checkpoints/`.
          which: "best" (lowest validation loss; falls back to "latest") or "latest".

        Raises:
          CheckpointError: missing files, or a checkpoint that does not fit the saved config.
        """
        from opgen_jax.policy.checkpoint import read_saved_config, restore_checkpoint
        from opgen_jax.policy.trainer import get_trainer

        directory = Path(directory)
        if not directory.is_dir():
            raise CheckpointError(f"no policy folder {directory}; train one with `opgen train`")
        cfg, stats = read_saved_config(directory)
        if which not in ("best", "latest"):
            raise CheckpointError(f"which={which!r}: expected 'best' or 'latest'")
        ckpt = directory / "checkpoints" / which
        if which == "best" and not (ckpt.is_dir() and any(ckpt.iterdir())):
            ckpt = directory / "checkpoints" / "latest"
        # Restoring onto one device: inference needs no data parallelism.
        state, _ = restore_checkpoint(ckpt, get_trainer(cfg, jax.local_devices()[:1]))
        return cls(cfg, state.ema_params, stats)

    def _act_impl(self, params, images, key):
        cfg = self.cfg
        b = images.shape[0]
        # The noise is drawn for the true batch, then the batch is padded to a multiple of the
        # devices and sharded: every sample sees the same noise whatever the device count.
        x_init = jax.random.normal(key, (b, cfg.pred_horizon, cfg.action_dim), jnp.float32)
        pad = -b % len(self.devices)
        if pad:
            images = jnp.concatenate([images, jnp.zeros((pad, *images.shape[1:]), images.dtype)])
            x_init = jnp.concatenate([x_init, jnp.zeros((pad, *x_init.shape[1:]), x_init.dtype)])
        if len(self.devices) > 1:
            images = jax.lax.with_sharding_constraint(images, self._batch)
            x_init = jax.lax.with_sharding_constraint(x_init, self._batch)
        img = to_unit_range(jax.vmap(center_crop, in_axes=(0, None))(images, cfg.input_size))
        cond = self._net.apply(params, img, method="encode")

        def eps_fn(x, t):
            return self._net.apply(params, x, t, cond, method="denoise")

        x = ddim_sample(eps_fn, self._schedule, x_init.shape, key, cfg.num_inference_steps, cfg.clip_sample,
                        x_init=x_init)
        return self.normalizer.unnormalize(x[:b])

    def act(self, images, key) -> jax.Array:
        """Predicts action chunks.

        Args:
          images: (B, image_size, image_size, 3) uint8 wrist-camera images.
          key: PRNG key for the DDIM initial noise.

        Returns:
          (B, pred_horizon, action_dim) float32 unnormalised actions [t, angle-axis, gripper].
        """
        s = self.cfg.image_size
        if images.ndim != 4 or tuple(images.shape[1:]) != (s, s, 3) or images.dtype != jnp.uint8:
            raise ValueError(f"images: expected (B, {s}, {s}, 3) uint8, got {images.shape} {images.dtype}")
        images = jax.device_put(np.asarray(images) if not isinstance(images, jax.Array) else images,
                                self._replicated)
        return self._act(self.params, images, jax.device_put(key, self._replicated))
