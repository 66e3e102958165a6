"""ConditionalUnet1D noise model over the action sequence, with FiLM conditioning (diffusion_policy)."""

from __future__ import annotations

import math
from typing import Any

import flax.linen as nn
import jax
import jax.numpy as jnp

from opgen_jax.policy.conv import conv_function

__all__ = ["ConditionalUnet1D", "sinusoidal_embedding"]


def sinusoidal_embedding(t, dim: int):
    """diffusion_policy's SinusoidalPosEmb: [sin(t w), cos(t w)], w geometric from 1 to 1/10000.

    Args:
      t: (B,) diffusion steps (any numeric dtype).
      dim: even embedding size.

    Returns:
      (B, dim) float32.
    """
    half = dim // 2
    freqs = jnp.exp(jnp.arange(half, dtype=jnp.float32) * -(math.log(10000.0) / (half - 1)))
    args = jnp.asarray(t, jnp.float32)[:, None] * freqs[None, :]
    return jnp.concatenate([jnp.sin(args), jnp.cos(args)], axis=-1)


class _Conv1dBlock(nn.Module):
    features: int
    kernel_size: int
    n_groups: int
    dtype: Any = jnp.float32
    conv: str = "lax"

    @nn.compact
    def __call__(self, x):  # x: (B, L, C), channels last
        x = nn.Conv(self.features, (self.kernel_size,), padding=self.kernel_size // 2, dtype=self.dtype,
                    conv_general_dilated=conv_function(self.conv))(x)
        x = nn.GroupNorm(self.n_groups, dtype=self.dtype)(x)
        return jax.nn.mish(x)


class _CondResBlock1D(nn.Module):
    features: int
    kernel_size: int
    n_groups: int
    dtype: Any = jnp.float32
    conv: str = "lax"

    @nn.compact
    def __call__(self, x, cond):
        out = _Conv1dBlock(self.features, self.kernel_size, self.n_groups, self.dtype, self.conv)(x)
        # FiLM: per-channel scale and bias predicted from the condition, broadcast over time.
        film = nn.Dense(2 * self.features, dtype=self.dtype)(jax.nn.mish(cond))
        scale, bias = jnp.split(film[:, None, :], 2, axis=-1)
        out = scale * out + bias
        out = _Conv1dBlock(self.features, self.kernel_size, self.n_groups, self.dtype, self.conv)(out)
        if x.shape[-1] != self.features:
            x = nn.Conv(self.features, (1,), dtype=self.dtype, conv_general_dilated=conv_function(self.conv),
                        name="residual")(x)
        return out + x


class ConditionalUnet1D(nn.Module):
    """1-D U-Net over time with FiLM from [global condition, diffusion-step embedding].

    Attributes:
      down_dims: channels per level; the sequence is halved between levels.
      kernel_size: convolution kernel (5).
      n_groups: GroupNorm groups (8).
      step_embed_dim: sinusoidal step embedding size (256).
      dtype: compute dtype.
      conv: "lax" (lax.conv_general_dilated) or "matmul" (`opgen_jax.policy.conv`: the same function
        as patches times a matrix, which vmaps into batched matrix products for grouped training).
    """

    down_dims: tuple[int, ...] = (256, 512, 1024)
    kernel_size: int = 5
    n_groups: int = 8
    step_embed_dim: int = 256
    dtype: Any = jnp.float32
    conv: str = "lax"

    @nn.compact
    def __call__(self, sample, timestep, global_cond):
        """Predicts the noise.

        Args:
          sample: (B, T, D) noisy normalised actions.
          timestep: (B,) diffusion steps.
          global_cond: (B, C) observation features.

        Returns:
          (B, T, D) float32 noise prediction.
        """
        action_dim = sample.shape[-1]
        x = sample.astype(self.dtype)
        emb = sinusoidal_embedding(timestep, self.step_embed_dim)
        emb = nn.Dense(4 * self.step_embed_dim, dtype=self.dtype, name="step_mlp_0")(emb)
        emb = nn.Dense(self.step_embed_dim, dtype=self.dtype, name="step_mlp_1")(jax.nn.mish(emb))
        cond = jnp.concatenate([emb, global_cond.astype(emb.dtype)], axis=-1)
        cf = conv_function(self.conv)
        blk = lambda f, name: _CondResBlock1D(f, self.kernel_size, self.n_groups, self.dtype, self.conv, name=name)  # noqa: E731

        skips = []
        n_levels = len(self.down_dims)
        for i, f in enumerate(self.down_dims):
            x = blk(f, f"down{i}_0")(x, cond)
            x = blk(f, f"down{i}_1")(x, cond)
            skips.append(x)
            if i < n_levels - 1:
                x = nn.Conv(f, (3,), strides=(2,), padding=1, dtype=self.dtype, conv_general_dilated=cf,
                            name=f"downsample{i}")(x)
        mid = self.down_dims[-1]
        x = blk(mid, "mid_0")(x, cond)
        x = blk(mid, "mid_1")(x, cond)
        # diffusion_policy concatenates the deepest skip too and upsamples after every up level.
        for j, f in enumerate(reversed(self.down_dims[:-1])):
            x = jnp.concatenate([x, skips.pop()], axis=-1)
            x = blk(f, f"up{j}_0")(x, cond)
            x = blk(f, f"up{j}_1")(x, cond)
            # PyTorch ConvTranspose1d(k=4, s=2, p=1) == lax padding k-1-p = 2 on each side. flax's
            # ConvTranspose (kernel not flipped) is a convolution of the input dilated by the stride,
            # which is how the matmul form computes it (same parameter names and shapes).
            if self.conv == "lax":
                x = nn.ConvTranspose(f, (4,), strides=(2,), padding=((2, 2),), dtype=self.dtype,
                                     name=f"upsample{j}")(x)
            else:
                x = nn.Conv(f, (4,), padding=((2, 2),), input_dilation=(2,), dtype=self.dtype,
                            conv_general_dilated=cf, name=f"upsample{j}")(x)
        x = _Conv1dBlock(self.down_dims[0], self.kernel_size, self.n_groups, self.dtype, self.conv,
                         name="final_block")(x)
        x = nn.Conv(action_dim, (1,), dtype=self.dtype, conv_general_dilated=cf, name="final_conv")(x)
        return x.astype(jnp.float32)
