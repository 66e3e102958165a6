"""Per-sample image preprocessing (crop, scaling to [-1, 1]) and per-dimension action normalisation."""

from __future__ import annotations

import flax.struct
import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["Normalizer", "to_unit_range", "random_crop", "center_crop"]


@flax.struct.dataclass
class Normalizer:
    """Affine map of each action dimension from [min, max] to [-1, 1] (diffusion_policy's
    SingleFieldLinearNormalizer): dimensions with a range below 1e-4 map to 0 instead of dividing by ~0.

    Attributes:
      scale: (D,) float32; offset: (D,) float32; normalised = a * scale + offset.
    """

    scale: jax.Array
    offset: jax.Array

    @classmethod
    def from_min_max(cls, amin, amax, range_eps: float = 1e-4) -> Normalizer:
        amin = np.asarray(amin, np.float64)
        amax = np.asarray(amax, np.float64)
        rng = amax - amin
        const = rng < range_eps
        rng = np.where(const, 2.0, rng)
        scale = 2.0 / rng
        offset = np.where(const, -amin, -1.0 - scale * amin)
        return cls(jnp.asarray(scale, jnp.float32), jnp.asarray(offset, jnp.float32))

    def normalize(self, a):
        return a * self.scale + self.offset

    def unnormalize(self, x):
        return (x - self.offset) / self.scale


def to_unit_range(img_u8):
    """uint8 images -> float32 in [-1, 1]."""
    return img_u8.astype(jnp.float32) / 127.5 - 1.0


def random_crop(img, key, size: int):
    """One image (H, W, C) -> a uniformly placed (size, size, C) crop."""
    h, w = img.shape[0], img.shape[1]
    ky, kx = jax.random.split(key)
    y = jax.random.randint(ky, (), 0, h - size + 1)
    x = jax.random.randint(kx, (), 0, w - size + 1)
    return jax.lax.dynamic_slice(img, (y, x, 0), (size, size, img.shape[2]))


def center_crop(img, size: int):
    """One image (H, W, C) -> its central (size, size, C) crop."""
    y = (img.shape[0] - size) // 2
    x = (img.shape[1] - size) // 2
    return img[y:y + size, x:x + size]
