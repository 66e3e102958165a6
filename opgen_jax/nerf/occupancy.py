"""Occupancy grid for empty-space skipping: lookup and the EMA update from density samples."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from opgen_jax.nerf.config import NerfConfig
from opgen_jax.nerf.field import NerfNet, occupancy_threshold

__all__ = ["lookup", "update_occupancy"]


def lookup(bits: jax.Array, x_unit: jax.Array) -> jax.Array:
    """Occupancy of unit-cube points.

    Args:
      bits: `(R, R, R)` bool grid.
      x_unit: `(..., 3)` points in [0, 1]^3 (clipped).

    Returns:
      `(...)` bool.
    """
    R = bits.shape[0]
    i = jnp.clip(jnp.floor(x_unit * R).astype(jnp.int32), 0, R - 1)
    return bits[i[..., 0], i[..., 1], i[..., 2]]


def update_occupancy(
    params: dict, occ_density: jax.Array, key: jax.Array, cfg: NerfConfig, *, warm: jax.Array
) -> tuple[jax.Array, jax.Array]:
    """One Instant-NGP grid update: density at a jittered point per cell, max with decayed EMA.

    Every cell is refreshed at once (static shapes; R^3 network evaluations, chunked over x
    slices to bound memory). The bitfield is dilated by one cell so that a surface straddling a
    cell boundary sampled on its empty side is not culled.

    Args:
      params: network parameters.
      occ_density: `(R, R, R)` previous EMA density (world units).
      key: PRNG key for the in-cell jitter.
      cfg: field config.
      warm: scalar bool; while False (warm-up) every cell stays occupied.

    Returns:
      new `occ_density (R, R, R)` and `occ_bits (R, R, R)`.
    """
    R = cfg.occ_resolution
    net = NerfNet(cfg)
    g = jnp.stack(jnp.meshgrid(*(jnp.arange(R, dtype=jnp.float32),) * 3, indexing="ij"), -1)
    x = (g + jax.random.uniform(key, g.shape)) / R  # (R, R, R, 3)

    def slab(xs):
        s, _ = net.apply(params, xs.reshape(-1, 3), method=NerfNet.density_and_geo)
        return s.reshape(xs.shape[:-1])

    sigma = jax.lax.map(slab, x)  # (R, R, R), one x-slab per call
    new = jnp.maximum(occ_density * cfg.occ_decay, jax.lax.stop_gradient(sigma))
    occ = (new > occupancy_threshold(cfg)).astype(jnp.float32)
    occ = jax.lax.reduce_window(occ, 0.0, jax.lax.max, (3, 3, 3), (1, 1, 1), "SAME") > 0
    bits = jnp.where(warm, occ, True)
    return new, bits
