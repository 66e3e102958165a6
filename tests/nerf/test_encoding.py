"""Hash encoding: level resolutions, shapes, determinism, and trilinear interpolation vs float64 references."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from opgen_jax.errors import ConfigError
from opgen_jax.nerf import NerfConfig, hash_encode, level_resolutions
from opgen_jax.nerf.encoding import init_table

PRIMES = (1, 2654435761, 805459861)


def np_hash_encode(table: np.ndarray, x: np.ndarray, res: np.ndarray) -> np.ndarray:
    """Float64 loop reference of Instant-NGP's encoding (dense coarse levels, hashed fine ones)."""
    L, T, F = table.shape
    out = np.zeros((len(x), L, F))
    for lvl, r in enumerate(res):
        pos = np.clip(x, 0, 1) * r
        p0 = np.floor(pos).astype(np.int64)
        frac = pos - p0
        for corner in range(8):
            o = np.array([(corner >> d) & 1 for d in range(3)])
            c = p0 + o
            if (r + 1) ** 3 <= T:
                idx = c[:, 0] + c[:, 1] * (r + 1) + c[:, 2] * (r + 1) ** 2
            else:
                idx = (c[:, 0] * PRIMES[0]) ^ (c[:, 1] * PRIMES[1]) ^ (c[:, 2] * PRIMES[2])
            idx = (idx % 2**32) & (T - 1)
            w = np.prod(np.where(o > 0, frac, 1 - frac), axis=1)
            out[:, lvl] += w[:, None] * table[lvl, idx]
    return out.reshape(len(x), L * F)


def test_level_resolutions_geometric():
    res = level_resolutions(16, 16, 2048)
    assert res[0] == 16 and res[-1] == 2048 and len(res) == 16
    ratios = res[1:] / res[:-1]
    np.testing.assert_allclose(ratios, (2048 / 16) ** (1 / 15), rtol=0.07)


def test_shapes_and_determinism():
    t1 = init_table(jax.random.key(3), 4, 2**10, 2)
    t2 = init_table(jax.random.key(3), 4, 2**10, 2)
    np.testing.assert_array_equal(t1, t2)
    assert t1.shape == (4, 1024, 2) and float(jnp.abs(t1).max()) <= 1e-4
    x = jax.random.uniform(jax.random.key(0), (37, 3))
    res = level_resolutions(4, 4, 64)
    f = hash_encode(t1, x, res)
    assert f.shape == (37, 8) and f.dtype == jnp.float32
    np.testing.assert_array_equal(f, hash_encode(t1, x, res))


def test_matches_float64_reference():
    table = np.asarray(jax.random.normal(jax.random.key(1), (5, 2**9, 2)))
    res = level_resolutions(5, 4, 40)  # levels 0-1 dense ((r+1)^3 <= 512), the rest hashed
    assert (res[0] + 1) ** 3 <= 2**9 < (res[-1] + 1) ** 3
    x = np.random.default_rng(0).uniform(0, 1, (200, 3))
    got = np.asarray(hash_encode(jnp.asarray(table, jnp.float32), jnp.asarray(x, jnp.float32), res))
    np.testing.assert_allclose(got, np_hash_encode(table, x, res), atol=2e-5)


def test_dense_level_is_trilinear_interpolation_of_the_grid():
    r = 7
    table = np.asarray(jax.random.normal(jax.random.key(2), (1, 512, 1)))
    grid = table[0, : (r + 1) ** 3, 0].reshape(r + 1, r + 1, r + 1)  # index x + y(r+1) + z(r+1)^2
    axis = np.linspace(0, 1, r + 1)
    interp = RegularGridInterpolator((axis, axis, axis), np.transpose(grid, (2, 1, 0)))
    x = np.random.default_rng(1).uniform(0, 1, (100, 3))
    got = np.asarray(hash_encode(jnp.asarray(table, jnp.float32), jnp.asarray(x, jnp.float32),
                                 np.array([r])))[:, 0]
    np.testing.assert_allclose(got, interp(x), atol=1e-5)


def test_continuity():
    # Trilinear interpolation is Lipschitz: a step of eps moves features by at most
    # 3 * eps * r_max * 2 * max|table| (per level); far points differ by O(max|table|).
    table = jax.random.normal(jax.random.key(4), (6, 2**12, 2))
    res = level_resolutions(6, 8, 128)
    x = jax.random.uniform(jax.random.key(5), (500, 3), minval=0.1, maxval=0.9)
    eps = 1e-5
    step = jax.random.normal(jax.random.key(6), x.shape)
    step = eps * step / jnp.linalg.norm(step, axis=-1, keepdims=True)
    d_near = jnp.abs(hash_encode(table, x + step, res) - hash_encode(table, x, res)).max()
    bound = 3 * eps * res.max() * 2 * float(jnp.abs(table).max())
    assert float(d_near) <= bound
    d_far = jnp.abs(hash_encode(table, x[::-1], res) - hash_encode(table, x, res)).mean()
    assert float(d_far) > 100 * float(d_near)


def test_config_validation():
    with pytest.raises(ConfigError, match="nerf.half_size"):
        NerfConfig(half_size=0.0)
    with pytest.raises(ConfigError, match="compute_dtype"):
        NerfConfig(compute_dtype="float16")
    with pytest.raises(ConfigError, match="unknown nerf option"):
        NerfConfig.from_dict({"n_levles": 3})
    c = NerfConfig.smoke(center=[0.0, 0.0, 0.1])
    assert NerfConfig.from_dict(c.to_dict()) == c and hash(c) == hash(NerfConfig.from_dict(c.to_dict()))
