"""Fitting a field to posed, masked views: init / jitted scan chunks / host loop with progress."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import struct
from tqdm.auto import tqdm

from opgen_jax.errors import ConfigError
from opgen_jax.geometry.cameras import Views, pixel_rays
from opgen_jax.nerf.config import NerfConfig
from opgen_jax.nerf.field import Field, init_field
from opgen_jax.nerf.occupancy import update_occupancy
from opgen_jax.nerf.render import _march, distortion_loss, volume_weights

__all__ = ["RayData", "TrainState", "make_optimizer", "ray_data", "train_init", "train_chunk", "fit"]


@struct.dataclass
class RayData:
    """Every training ray, flattened over views and pixels (stays on device).

    Attributes:
      origins, dirs: `(R, 3)` world rays.
      rgb: `(R, 3)` float32 targets, composited over the config's background with the masks.
      mask: `(R,)` float32 object masks.
    """

    origins: jax.Array
    dirs: jax.Array
    rgb: jax.Array
    mask: jax.Array


@struct.dataclass
class TrainState:
    """Everything a training step changes. The optimiser is rebuilt from the static config."""

    params: dict
    opt_state: optax.OptState
    occ_density: jax.Array
    occ_bits: jax.Array
    step: jax.Array
    key: jax.Array
    cfg: NerfConfig = struct.field(pytree_node=False)

    def field(self) -> Field:
        return Field(self.params, self.occ_density, self.occ_bits, self.cfg)


def make_optimizer(cfg: NerfConfig) -> optax.GradientTransformation:
    """Adam (Instant-NGP: lr 1e-2, betas 0.9/0.99, eps 1e-15) with exponential decay."""
    sched = optax.exponential_decay(cfg.lr, cfg.lr_decay_steps, cfg.lr_decay_rate)
    return optax.adam(sched, b1=0.9, b2=0.99, eps=cfg.adam_eps)


def ray_data(views: Views, cfg: NerfConfig) -> RayData:
    """Flatten views into training rays; pixels outside the masks get `cfg.background`.

    `fit` composites the targets itself, so callers may pass views with any background (e.g.
    the table) as long as the masks are right.
    """
    imgs = np.asarray(views.images)
    masks = np.asarray(views.masks)
    if imgs.ndim != 4 or imgs.shape[-1] != 3:
        raise ConfigError(f"views.images must be (N, H, W, 3) uint8, got shape {imgs.shape}")
    if masks.shape != imgs.shape[:3]:
        raise ConfigError(f"views.masks shape {masks.shape} does not match images {imgs.shape[:3]}")
    intr = views.cameras.intrinsics
    if (intr.height, intr.width) != imgs.shape[1:3]:
        raise ConfigError(
            f"views.cameras.intrinsics is {intr.height}x{intr.width} but images are "
            f"{imgs.shape[1]}x{imgs.shape[2]}")
    o, d = pixel_rays(intr, jnp.asarray(views.cameras.poses, jnp.float32))
    rgb = imgs.astype(np.float32) / 255.0
    m = masks.astype(bool)
    rgb = np.where(m[..., None], rgb, np.asarray(cfg.background, np.float32))
    return RayData(
        origins=o.reshape(-1, 3), dirs=d.reshape(-1, 3),
        rgb=jnp.asarray(rgb.reshape(-1, 3)), mask=jnp.asarray(m.reshape(-1), jnp.float32),
    )


def train_init(cfg: NerfConfig, key: jax.Array) -> TrainState:
    """Fresh parameters, optimiser state and a fully occupied grid."""
    k_init, k_state = jax.random.split(key)
    f = init_field(cfg, k_init)
    return TrainState(
        params=f.params, opt_state=make_optimizer(cfg).init(f.params),
        occ_density=f.occ_density, occ_bits=f.occ_bits,
        step=jnp.zeros((), jnp.int32), key=k_state, cfg=cfg,
    )


def _loss(params, bits, batch: RayData, jitter, cfg: NerfConfig):
    rgb, alpha, _, sigma, t, delta = _march(params, bits, batch.origins, batch.dirs, cfg, jitter)
    l_rgb = jnp.mean((rgb - batch.rgb) ** 2)
    a = jnp.clip(alpha, 1e-5, 1.0 - 1e-5)
    l_mask = -jnp.mean(batch.mask * jnp.log(a) + (1.0 - batch.mask) * jnp.log1p(-a))
    loss = l_rgb + cfg.mask_weight * l_mask
    if cfg.distortion_weight > 0:
        scale = 1.0 / (2.0 * cfg.half_size)  # distances in box units: weight is scale-free
        w = volume_weights(sigma, delta)
        loss = loss + cfg.distortion_weight * jnp.mean(distortion_loss(w, t * scale, delta * scale))
    return loss, l_rgb


def _step(state: TrainState, data: RayData) -> tuple[TrainState, jax.Array]:
    cfg = state.cfg
    key, k_ray, k_jit, k_occ = jax.random.split(state.key, 4)
    idx = jax.random.randint(k_ray, (cfg.batch_rays,), 0, data.origins.shape[0])
    batch = jax.tree.map(lambda a: a[idx], data)
    jitter = jax.random.uniform(k_jit, (cfg.batch_rays,))
    (_, mse), grads = jax.value_and_grad(_loss, has_aux=True)(
        state.params, state.occ_bits, batch, jitter, cfg)
    updates, opt_state = make_optimizer(cfg).update(grads, state.opt_state, state.params)
    params = optax.apply_updates(state.params, updates)
    step = state.step + 1

    def upd(_):
        return update_occupancy(params, state.occ_density, k_occ, cfg,
                                warm=step >= cfg.occ_warmup_steps)

    occ_density, occ_bits = jax.lax.cond(
        step % cfg.occ_update_every == 0, upd, lambda _: (state.occ_density, state.occ_bits), None)
    new = state.replace(params=params, opt_state=opt_state, occ_density=occ_density,
                        occ_bits=occ_bits, step=step, key=key)
    return new, mse


@partial(jax.jit, static_argnames=("n_steps",))
def train_chunk(state: TrainState, data: RayData, n_steps: int) -> tuple[TrainState, jax.Array]:
    """`n_steps` optimisation steps in one `lax.scan`.

    Returns:
      the new state and the mean RGB MSE over the chunk (scalar).
    """
    state, mse = jax.lax.scan(lambda s, _: _step(s, data), state, None, length=n_steps)
    return state, jnp.mean(mse)


def fit(
    views: Views, cfg: NerfConfig, key: jax.Array, *, progress: bool = True,
    callback: Callable[[Field, int], bool] | None = None,
) -> Field:
    """Fit a field to posed views with masks.

    Loss: RGB MSE + `mask_weight` x alpha-vs-mask BCE + `distortion_weight` x distortion.

    Pixels outside `views.masks` are replaced by `cfg.background` here, so the field learns the
    object alone over a constant background; the table is never reconstructed (rays are also
    clipped to the scene box).

    Args:
      views: `N` posed images `(N, H, W, 3)` u8 with masks `(N, H, W)`.
      cfg: field and trainer config.
      key: PRNG key (initialisation, ray batches, stratified jitter, grid jitter).
      progress: show a tqdm bar (ticks once per jitted chunk of `cfg.steps_per_chunk` steps).
      callback: optional `callback(field, step) -> stop`, called after every chunk on the host;
        returning True ends training early (used by benchmarks to stop at a target PSNR).

    Returns:
      the fitted `Field`.
    """
    data = ray_data(views, cfg)
    state = train_init(cfg, key)
    n_full, rest = divmod(cfg.n_steps, cfg.steps_per_chunk)
    chunks = [cfg.steps_per_chunk] * n_full + ([rest] if rest else [])
    bar = tqdm(total=cfg.n_steps, desc="nerf fit", unit="step", disable=not progress, leave=False)
    try:
        for n in chunks:
            state, mse = train_chunk(state, data, n)
            if progress:
                m = float(mse)
                bar.set_postfix(psnr=f"{-10.0 * np.log10(max(m, 1e-12)):.1f}")
            bar.update(n)
            if callback is not None and callback(state.field(), int(state.step)):
                break
    finally:
        bar.close()
    return state.field()
