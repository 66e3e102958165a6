"""Per-sample image preprocessing (crop, scaling to [-1, 1]) and per-dimension action normalisation."""

from __future__ import annotations

import flax.struct
import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["Normalizer", "to_unit_range", "random_crop", "center_crop", "colour_jitter"]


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


def colour_jitter(img, key, strength: float):
    """One float image (H, W, 3) in [0, 1] -> the same scene under a random change of appearance.

    Brightness gain in [1 - s, 1 + s], a per-channel gain in [1 - s/2, 1 + s/2] (colour cast),
    saturation in [1 - s, 1 + s] (blend with the pixel's grey) and a gamma of exp(U(-s/2, s/2)),
    s = `strength`. Every factor maps black to black, so the segmented background stays exactly
    the constant the simulator shows. Why: the augmented views come from a generated model whose
    colours and shading differ from the real object's (measured on `mug`: the policy closed the
    gripper 2-3.5 cm out on 55 % of simulator views and 3 % of the training views at the same
    poses); photometric jitter in the spirit of UMI's ColorJitter (Chi et al. 2024) makes the
    policy lean on shape rather than the generator's exact colours.
    """
    kb, kc, ks, kg = jax.random.split(key, 4)
    s = jnp.float32(strength)
    bright = jax.random.uniform(kb, (), minval=1.0 - s, maxval=1.0 + s)
    cast = jax.random.uniform(kc, (3,), minval=1.0 - s / 2, maxval=1.0 + s / 2)
    sat = jax.random.uniform(ks, (), minval=1.0 - s, maxval=1.0 + s)
    gamma = jnp.exp(jax.random.uniform(kg, (), minval=-s / 2, maxval=s / 2))
    grey = jnp.mean(img, axis=-1, keepdims=True)
    out = grey + sat * (img - grey)
    out = jnp.clip(out * bright * cast, 0.0, 1.0)
    return out ** gamma
