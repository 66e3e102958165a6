"""DDPM noise schedule and training target, DDIM sampling in a lax.scan, and the EMA decay schedule.

Hand-written (there is no maintained JAX port of diffusers' schedulers); each formula follows
diffusers' DDPMScheduler / DDIMScheduler / EMAModel as diffusion_policy configures them, and the
tests check them against closed forms.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

__all__ = [
    "squaredcos_cap_v2_betas",
    "NoiseSchedule",
    "make_schedule",
    "q_sample",
    "ddim_timesteps",
    "ddim_sample",
    "ema_decay",
]


def squaredcos_cap_v2_betas(num_steps: int, max_beta: float = 0.999) -> np.ndarray:
    """Betas of the cosine schedule (Nichol & Dhariwal), diffusers' `betas_for_alpha_bar`.

    Returns:
      (num_steps,) float64 betas, beta_i = min(1 - abar((i+1)/T) / abar(i/T), max_beta).
    """
    def alpha_bar(t):
        return math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2

    return np.array([min(1 - alpha_bar((i + 1) / num_steps) / alpha_bar(i / num_steps), max_beta)
                     for i in range(num_steps)], dtype=np.float64)


class NoiseSchedule:
    """Static DDPM schedule arrays (float32 device constants)."""

    def __init__(self, num_train_timesteps: int):
        betas = squaredcos_cap_v2_betas(num_train_timesteps)
        self.num_train_timesteps = num_train_timesteps
        self.betas = jnp.asarray(betas, jnp.float32)
        self.alphas_cumprod = jnp.asarray(np.cumprod(1.0 - betas), jnp.float32)


def make_schedule(num_train_timesteps: int) -> NoiseSchedule:
    return NoiseSchedule(num_train_timesteps)


def q_sample(schedule: NoiseSchedule, x0, noise, t):
    """Forward diffusion x_t = sqrt(abar_t) x0 + sqrt(1 - abar_t) eps.

    Args:
      x0: (B, ...) clean samples; noise: same shape; t: (B,) int steps in [0, T).

    Returns:
      (B, ...) noisy samples.
    """
    abar = schedule.alphas_cumprod[t].reshape((-1,) + (1,) * (x0.ndim - 1))
    return jnp.sqrt(abar) * x0 + jnp.sqrt(1.0 - abar) * noise


def ddim_timesteps(num_train_timesteps: int, num_inference_steps: int) -> np.ndarray:
    """diffusers' DDIM "leading" spacing: (arange(n) * (T // n))[::-1], e.g. 90, 84, ..., 0 for 100/16."""
    ratio = num_train_timesteps // num_inference_steps
    return (np.arange(num_inference_steps) * ratio)[::-1].astype(np.int32)


def ddim_sample(
    eps_fn: Callable[[jax.Array, jax.Array], jax.Array],
    schedule: NoiseSchedule,
    shape: tuple[int, ...],
    key: jax.Array,
    num_inference_steps: int,
    clip_sample: bool = True,
    x_init: jax.Array | None = None,
) -> jax.Array:
    """Deterministic DDIM (eta = 0) from Gaussian noise, as diffusers' DDIMScheduler with
    set_alpha_to_one=True and epsilon prediction.

    Args:
      eps_fn: (x (B, ...), t (B,) int32) -> predicted noise (B, ...).
      shape: (B, ...) sample shape.
      key: PRNG key for the initial noise.
      num_inference_steps: DDIM steps.
      clip_sample: clip the predicted x0 to [-1, 1].
      x_init: the initial noise, `shape`, instead of drawing it from `key` (`key` is then unused).

    Returns:
      (B, ...) float32 samples.
    """
    ts = ddim_timesteps(schedule.num_train_timesteps, num_inference_steps)
    ratio = schedule.num_train_timesteps // num_inference_steps
    abar = schedule.alphas_cumprod
    if x_init is None:
        x = jax.random.normal(key, shape, jnp.float32)
    else:
        if tuple(x_init.shape) != tuple(shape):
            raise ValueError(f"x_init: expected shape {tuple(shape)}, got {tuple(x_init.shape)}")
        x = x_init.astype(jnp.float32)

    def step(x, t):
        prev = t - ratio
        a_t = abar[t]
        a_prev = jnp.where(prev >= 0, abar[jnp.maximum(prev, 0)], 1.0)
        eps = eps_fn(x, jnp.full((shape[0],), t, jnp.int32))
        x0 = (x - jnp.sqrt(1.0 - a_t) * eps) / jnp.sqrt(a_t)
        if clip_sample:
            x0 = jnp.clip(x0, -1.0, 1.0)
        return jnp.sqrt(a_prev) * x0 + jnp.sqrt(1.0 - a_prev) * eps, None

    x, _ = jax.lax.scan(step, x, jnp.asarray(ts))
    return x


def ema_decay(step, *, power: float = 0.75, max_decay: float = 0.9999, min_decay: float = 0.0,
              inv_gamma: float = 1.0, update_after_step: int = 0):
    """diffusers / diffusion_policy EMAModel decay at optimisation step `step` (0-based count of
    updates already made): 0 for the first update(s), then 1 - (1 + s / inv_gamma)^-power, clamped.
    """
    s = jnp.maximum(0, jnp.asarray(step) - update_after_step - 1).astype(jnp.float32)
    value = 1.0 - (1.0 + s / inv_gamma) ** (-power)
    return jnp.where(s <= 0, 0.0, jnp.clip(value, min_decay, max_decay))
