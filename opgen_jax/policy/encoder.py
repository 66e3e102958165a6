"""ResNet18 image encoder with GroupNorm in place of BatchNorm, trained from scratch (paper §III-E)."""

from __future__ import annotations

from typing import Any

import flax.linen as nn
import jax.numpy as jnp

from opgen_jax.policy.conv import conv_function

__all__ = ["ResNet18GN", "gn_groups"]


def gn_groups(channels: int) -> int:
    """diffusion_policy's `replace_bn_with_gn`: channels // 16 groups (at least one)."""
    return max(1, channels // 16)


class _BasicBlock(nn.Module):
    features: int
    strides: int
    dtype: Any = jnp.float32
    conv: str = "lax"

    @nn.compact
    def __call__(self, x):
        conv = lambda f, k, s, name: nn.Conv(  # noqa: E731
            f, (k, k), (s, s), padding=k // 2 if k > 1 else 0, use_bias=False, dtype=self.dtype,
            conv_general_dilated=conv_function(self.conv), name=name)
        norm = lambda name: nn.GroupNorm(gn_groups(self.features), dtype=self.dtype, name=name)  # noqa: E731
        y = nn.relu(norm("gn1")(conv(self.features, 3, self.strides, "conv1")(x)))
        y = norm("gn2")(conv(self.features, 3, 1, "conv2")(y))
        if x.shape[-1] != self.features or self.strides != 1:
            x = norm("gn_down")(conv(self.features, 1, self.strides, "conv_down")(x))
        return nn.relu(x + y)


class ResNet18GN(nn.Module):
    """torchvision's ResNet18 topology with GroupNorm, global average pooling and no fc head.

    Attributes:
      width: channels of the first stage (64 = ResNet18; the output has 8 * width features).
      dtype: compute dtype (parameters stay float32).
      conv: "lax" or "matmul" (see `ConditionalUnet1D`).
    """

    width: int = 64
    dtype: Any = jnp.float32
    conv: str = "lax"

    @nn.compact
    def __call__(self, x):
        """Encodes images.

        Args:
          x: (B, H, W, 3) float images in [-1, 1].

        Returns:
          (B, 8 * width) float32 features.
        """
        x = x.astype(self.dtype)
        x = nn.Conv(self.width, (7, 7), (2, 2), padding=3, use_bias=False, dtype=self.dtype,
                    conv_general_dilated=conv_function(self.conv), name="conv1")(x)
        x = nn.relu(nn.GroupNorm(gn_groups(self.width), dtype=self.dtype, name="gn1")(x))
        x = nn.max_pool(x, (3, 3), (2, 2), padding=((1, 1), (1, 1)))
        for stage in range(4):
            feats = self.width * 2**stage
            for block in range(2):
                strides = 2 if (stage > 0 and block == 0) else 1
                x = _BasicBlock(feats, strides, self.dtype, self.conv, name=f"layer{stage + 1}_{block}")(x)
        return jnp.mean(x.astype(jnp.float32), axis=(1, 2))
