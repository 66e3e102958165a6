"""The policy network: ResNet18-GN image encoder feeding a ConditionalUnet1D noise model."""

from __future__ import annotations

from typing import Any

import flax.linen as nn
import jax.numpy as jnp

from opgen_jax.policy.config import PolicyConfig
from opgen_jax.policy.encoder import ResNet18GN
from opgen_jax.policy.unet import ConditionalUnet1D

__all__ = ["PolicyNet", "make_net"]


class PolicyNet(nn.Module):
    """eps_theta(I, a_k, k) of the paper's Eq. 1; `encode` and `denoise` are separate methods so
    that sampling encodes the image once and runs only the U-Net at each DDIM step."""

    resnet_width: int = 64
    down_dims: tuple[int, ...] = (256, 512, 1024)
    kernel_size: int = 5
    n_groups: int = 8
    step_embed_dim: int = 256
    dtype: Any = jnp.float32
    conv: str = "lax"

    def setup(self):
        self.encoder = ResNet18GN(self.resnet_width, self.dtype, self.conv)
        self.unet = ConditionalUnet1D(self.down_dims, self.kernel_size, self.n_groups,
                                      self.step_embed_dim, self.dtype, self.conv)

    def encode(self, images):
        """images: (B, h, w, 3) in [-1, 1] (already cropped) -> (B, 8 * resnet_width) features."""
        return self.encoder(images)

    def denoise(self, sample, timestep, cond):
        """sample (B, T, D), timestep (B,), cond (B, C) -> (B, T, D) predicted noise."""
        return self.unet(sample, timestep, cond)

    def __call__(self, images, sample, timestep):
        return self.denoise(sample, timestep, self.encode(images))


def make_net(cfg: PolicyConfig) -> PolicyNet:
    dtype = jnp.bfloat16 if cfg.compute_dtype == "bfloat16" else jnp.float32
    return PolicyNet(cfg.resnet_width, tuple(cfg.down_dims), cfg.kernel_size, cfg.n_groups,
                     cfg.diffusion_step_embed_dim, dtype, cfg.conv_impl)
