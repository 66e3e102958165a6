"""Multiresolution hash encoding (Instant-NGP, Müller et al. 2022) in pure JAX."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["level_resolutions", "hash_encode", "init_table"]

# Instant-NGP's spatial-hash primes (the first is 1 so that x stays coherent in memory).
_PRIMES = np.array([1, 2654435761, 805459861], dtype=np.uint32)
_CORNERS = np.array([[(i >> d) & 1 for d in range(3)] for i in range(8)], dtype=np.uint32)  # (8, 3)


def level_resolutions(n_levels: int, base_resolution: int, finest_resolution: int) -> np.ndarray:
    """Grid resolution of every level, geometric from base to finest (paper eq. 2-3).

    Returns:
      `(n_levels,)` int64 cells per axis.
    """
    if n_levels == 1:
        return np.array([base_resolution], dtype=np.int64)
    b = np.exp((np.log(finest_resolution) - np.log(base_resolution)) / (n_levels - 1))
    return np.floor(base_resolution * b ** np.arange(n_levels) + 1e-6).astype(np.int64)


def init_table(key: jax.Array, n_levels: int, table_size: int, n_features: int) -> jax.Array:
    """Feature tables `(n_levels, table_size, n_features)`, uniform in [-1e-4, 1e-4] (paper §4)."""
    return jax.random.uniform(key, (n_levels, table_size, n_features), jnp.float32, -1e-4, 1e-4)


def hash_encode(table: jax.Array, x: jax.Array, resolutions: np.ndarray) -> jax.Array:
    """Trilinearly interpolated multiresolution features of points in the unit cube.

    Coarse levels whose (N+1)^3 vertices fit in the table are indexed densely (no collisions);
    finer levels use the spatial hash. All levels are evaluated at once (static shapes), so one
    gather serves every level.

    Args:
      table: `(L, T, F)` feature tables, T a power of two.
      x: `(P, 3)` points in [0, 1]^3 (clipped).
      resolutions: `(L,)` static numpy ints, cells per axis per level.

    Returns:
      `(P, L * F)` features, in the table's dtype.
    """
    L, T, F = table.shape
    if T & (T - 1):
        raise ValueError(f"hash table size {T} must be a power of two")
    res = np.asarray(resolutions)
    x = jnp.clip(x, 0.0, 1.0)
    pos = x[:, None, :] * jnp.asarray(res, jnp.float32)[None, :, None]  # (P, L, 3)
    p0f = jnp.floor(pos)
    frac = pos - p0f
    p0 = p0f.astype(jnp.uint32)
    c = p0[:, :, None, :] + jnp.asarray(_CORNERS)[None, None]  # (P, L, 8, 3)
    # Dense index for coarse levels (stride N+1), spatial hash for fine ones; uint32 wraps by design.
    stride = (res + 1).astype(np.uint64)
    dense_ok = stride**3 <= T
    s1 = jnp.asarray(np.where(dense_ok, stride, 0).astype(np.uint32))[None, :, None]
    s2 = jnp.asarray(np.where(dense_ok, stride * stride, 0).astype(np.uint32))[None, :, None]
    dense_idx = c[..., 0] + c[..., 1] * s1 + c[..., 2] * s2
    primes = jnp.asarray(_PRIMES)
    hash_idx = (c[..., 0] * primes[0]) ^ (c[..., 1] * primes[1]) ^ (c[..., 2] * primes[2])
    idx = jnp.where(jnp.asarray(dense_ok)[None, :, None], dense_idx, hash_idx) & jnp.uint32(T - 1)
    level = jnp.arange(L, dtype=jnp.uint32)[None, :, None]
    feats = table[level, idx]  # (P, L, 8, F)
    corner = jnp.asarray(_CORNERS, frac.dtype)[None, None]  # (1, 1, 8, 3)
    w = jnp.prod(jnp.where(corner > 0, frac[:, :, None, :], 1.0 - frac[:, :, None, :]), axis=-1)
    out = jnp.sum(feats * w[..., None].astype(feats.dtype), axis=2)  # (P, L, F)
    return out.reshape(x.shape[0], L * F)
