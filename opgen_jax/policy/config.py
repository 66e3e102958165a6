"""Typed configuration of the diffusion policy (network, diffusion, optimiser, training loop)."""

from __future__ import annotations

import dataclasses
from typing import Any

from opgen_jax.errors import ConfigError
from opgen_jax.policy.conv import CONV_IMPLS

__all__ = ["PolicyConfig", "ARCH_FIELDS", "SCHEDULE_FIELDS"]


@dataclasses.dataclass
class PolicyConfig:
    """Diffusion policy settings; defaults are the paper's (§III-E) and diffusion_policy's.

    Smoke-sized values (CPU, seconds): `resnet_width=8, down_dims=(32, 64),
    diffusion_step_embed_dim=32, batch_size=32, num_steps=300, warmup_steps=20, eval_every=100,
    steps_per_call=50`.

    Attributes:
      image_size: side of the square input images (64).
      crop_size: side of a random crop in training and the centre crop at evaluation; 0 (the
        default) feeds the whole image. diffusion_policy crops about 90 % (58 of 64 px, this
        project's default until 2026-12-21); the paper does not say that it crops. At the
        bottleneck the crop's +-3 px stand for 1.3-2.1 cm sideways, and on mug, preset=paper, the
        Upper Bound without it scored 65 / 72 % (GT renderer, Narrow / Omni) against 39 / 23 % with
        it (docs/stops.md, "The crop"; experiments/results/2026-12-21_h200_ub_turned_nocrop_mug/).
      colour_jitter: strength s of the photometric training augmentation (brightness, colour
        cast, saturation, gamma; `data.colour_jitter`); 0 turns it off.
      resnet_width: channels of ResNet18's first stage (64 = the standard ResNet18, 512 features).
      down_dims: channels of the ConditionalUnet1D levels.
      kernel_size: 1-D convolution kernel of the U-Net.
      n_groups: GroupNorm groups in the U-Net.
      diffusion_step_embed_dim: size of the sinusoidal diffusion-step embedding.
      obs_horizon: observation frames (1).
      pred_horizon: predicted actions per sample (= action horizon, 4).
      action_dim: 7 = [t (3), angle-axis (3), gripper].
      num_train_timesteps: DDPM steps (100).
      num_inference_steps: DDIM steps at inference (16).
      beta_schedule: only "squaredcos_cap_v2".
      clip_sample: clip predicted x0 to [-1, 1] while sampling.
      use_ema, ema_power, ema_max_decay, ema_min_decay, ema_inv_gamma, ema_update_after_step:
        diffusers' EMAModel warm-up schedule of the weight average.
      lr, adam_b1, adam_b2, adam_eps, weight_decay, warmup_steps: AdamW with cosine decay.
      batch_size: global batch (split over devices; must be divisible by the device count).
      num_steps: optimiser steps.
      val_fraction: fraction of episodes held out for validation (at least one if > 0).
      eval_every: validation loss (and the best-so-far choice) every this many steps.
      checkpoint_every: write the checkpoints (best, then latest) and metrics.json at the first
        evaluation past each multiple of this many steps and at the end; 0 = at every evaluation. A paper-scale state is ~1.3 GB, and writing
        it at every evaluation cost as much time as the training between (session 6, H100): an
        improved policy found between writes is kept as a device copy until the next write. A
        killed run resumes from the last write; the numbers do not depend on this option.
      val_max_samples: validation samples scored at each evaluation (fixed set, fixed key).
      steps_per_call: training steps fused into one jitted lax.scan call.
      compute_dtype: "float32" or "bfloat16" (parameters stay float32).
      conv_impl: "lax" (lax.conv_general_dilated) or "matmul" (the same convolutions as patches
        times a matrix, `opgen_jax.policy.conv`: vmapped for grouped training they become batched
        matrix products instead of one grouped convolution). Same parameters and checkpoints; the
        numbers differ only by summation order.
      num_devices: data-parallel devices (0 = all local devices).
      group: grouped training of a sweep's jobs (`opgen run -m ... policy.group=auto`,
        docs/grouped-training.md): "off" trains each job alone; "auto" trains the jobs whose
        configs agree (`policy.group.group_key`) together, as one vmapped program on one device;
        an integer N does the same in groups of at most N. Changes no numbers and no files, so it
        is not part of the stage cache key.
    """

    image_size: int = 64
    crop_size: int = 0
    colour_jitter: float = 0.0
    resnet_width: int = 64
    down_dims: tuple[int, ...] = (256, 512, 1024)
    kernel_size: int = 5
    n_groups: int = 8
    diffusion_step_embed_dim: int = 256
    obs_horizon: int = 1
    pred_horizon: int = 4
    action_dim: int = 7
    num_train_timesteps: int = 100
    num_inference_steps: int = 16
    beta_schedule: str = "squaredcos_cap_v2"
    clip_sample: bool = True
    use_ema: bool = True
    ema_power: float = 0.75
    ema_max_decay: float = 0.9999
    ema_min_decay: float = 0.0
    ema_inv_gamma: float = 1.0
    ema_update_after_step: int = 0
    lr: float = 1e-4
    adam_b1: float = 0.95
    adam_b2: float = 0.999
    adam_eps: float = 1e-8
    weight_decay: float = 1e-6
    warmup_steps: int = 500
    batch_size: int = 64
    num_steps: int = 100_000
    val_fraction: float = 0.05
    eval_every: int = 1000
    checkpoint_every: int = 0
    val_max_samples: int = 1024
    steps_per_call: int = 100
    compute_dtype: str = "float32"
    conv_impl: str = "lax"
    num_devices: int = 0
    group: str = "off"

    def __post_init__(self):
        self.down_dims = tuple(int(d) for d in self.down_dims)
        self.validate()

    @property
    def input_size(self) -> int:
        """Side of the images the network sees: the crop, or the whole image when `crop_size` is 0."""
        return self.crop_size or self.image_size

    def validate(self) -> None:
        """Raises ConfigError naming the first out-of-range option."""
        def bad(name, why):
            raise ConfigError(f"policy.{name}={getattr(self, name)!r}: {why}")

        if not 0 <= self.crop_size <= self.image_size:
            bad("crop_size", f"must be in [0, image_size={self.image_size}] (0 = no crop, the whole image)")
        if not 0.0 <= self.colour_jitter < 1.0:
            bad("colour_jitter", "must be in [0, 1) (0 = off; 0.3 is a strong jitter)")
        if self.resnet_width <= 0:
            bad("resnet_width", "must be positive (64 = standard ResNet18)")
        if not self.down_dims or any(d % self.n_groups for d in self.down_dims):
            bad("down_dims", f"must be non-empty and divisible by n_groups={self.n_groups}")
        if self.pred_horizon % (2 ** (len(self.down_dims) - 1)):
            bad("pred_horizon", f"must be divisible by 2**(len(down_dims)-1) = {2 ** (len(self.down_dims) - 1)}")
        if self.obs_horizon != 1:
            bad("obs_horizon", "only 1 is supported (the paper's setting)")
        if self.beta_schedule != "squaredcos_cap_v2":
            bad("beta_schedule", "only 'squaredcos_cap_v2' is supported")
        if not 0 < self.num_inference_steps <= self.num_train_timesteps:
            bad("num_inference_steps", f"must be in (0, num_train_timesteps={self.num_train_timesteps}]")
        if self.compute_dtype not in ("float32", "bfloat16"):
            bad("compute_dtype", "must be 'float32' or 'bfloat16'")
        if self.conv_impl not in CONV_IMPLS:
            bad("conv_impl", f"must be one of {CONV_IMPLS}")
        if not 0.0 <= self.val_fraction < 1.0:
            bad("val_fraction", "must be in [0, 1)")
        for name in ("batch_size", "num_steps", "eval_every", "steps_per_call", "val_max_samples"):
            if getattr(self, name) <= 0:
                bad(name, "must be positive")
        if self.checkpoint_every < 0:
            bad("checkpoint_every", "must be >= 0 (0 = at every evaluation)")
        if self.num_devices < 0:
            bad("num_devices", "must be >= 0 (0 = all local devices)")
        self.group = str(self.group)
        if self.group not in ("off", "auto") and not (self.group.isdigit() and int(self.group) > 0):
            bad("group", "must be 'off', 'auto' or a positive group size such as 4")

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["down_dims"] = list(self.down_dims)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> PolicyConfig:
        """Builds a config from a dict; unknown keys raise ConfigError listing the valid ones."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ConfigError(f"unknown policy option(s) {unknown}; valid: {sorted(names)}")
        return cls(**d)

    def group_size(self) -> int | None:
        """None when `group` is off, else the largest group (0 = unbounded)."""
        return None if self.group == "off" else (0 if self.group == "auto" else int(self.group))

    def arch(self) -> dict[str, Any]:
        """The fields that fix the parameter and optimiser-state structure."""
        d = self.to_dict()
        return {k: d[k] for k in ARCH_FIELDS}


# How the training is scheduled and written, not what it computes: a finished policy folder is the
# same whatever they are, so they stay out of the stage cache key (and out of resume's config check).
SCHEDULE_FIELDS = frozenset({"group", "checkpoint_every"})

# Fields a checkpoint's pytree depends on; a mismatch makes it unusable.
ARCH_FIELDS = (
    "image_size", "crop_size", "resnet_width", "down_dims", "kernel_size", "n_groups",
    "diffusion_step_embed_dim", "obs_horizon", "pred_horizon", "action_dim",
    "num_train_timesteps",
)
