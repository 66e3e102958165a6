"""Ray-box clipping, occupancy-guided sampling and the volume-rendering quadrature vs closed forms."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from opgen_jax.nerf import NerfConfig, composite, ray_aabb
from opgen_jax.nerf.render import sample_along_rays


def test_ray_aabb_closed_form():
    o = jnp.array([[0.0, 0.0, -2.0], [0.5, 0.5, -2.0], [3.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    d = jnp.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    t0, t1, hit = ray_aabb(o, d, -jnp.ones(3), jnp.ones(3))
    np.testing.assert_allclose(t0[:2], [1.0, 1.0])
    np.testing.assert_allclose(t1[:2], [3.0, 3.0])
    assert list(np.asarray(hit)) == [True, True, False, True]
    assert float(t0[3]) == 0.0 and float(t1[3]) == pytest.approx(1.0)  # origin inside: t_near = 0


@pytest.mark.parametrize("sigma,length", [(5.0, 0.4), (40.0, 0.1), (0.5, 1.0)])
def test_constant_slab_transmittance(sigma, length):
    # S uniform samples through a slab of constant density: opacity = 1 - exp(-sigma L) exactly.
    S = 64
    t = jnp.linspace(0.0, length, S, endpoint=False)[None] + 0.5 * length / S
    c = jnp.array([0.2, 0.6, 0.9])
    rgb, alpha, dist = composite(
        jnp.full((1, S), sigma), jnp.broadcast_to(c, (1, S, 3)), t, jnp.array([length / S]),
        jnp.array([1.0, 1.0, 1.0]))
    a = 1.0 - np.exp(-sigma * length)
    assert float(alpha[0]) == pytest.approx(a, rel=1e-5)
    np.testing.assert_allclose(rgb[0], a * np.asarray(c) + (1.0 - a), rtol=1e-5)
    # expected distance: int_0^L t sigma e^{-sigma t} dt, up to the midpoint quadrature error
    ref = (1.0 - np.exp(-sigma * length) * (1.0 + sigma * length)) / sigma
    assert float(dist[0]) == pytest.approx(ref, rel=2e-3)


def test_two_slabs_with_a_gap_compose():
    # transmittance multiplies across slabs; the empty gap between them contributes nothing
    S = 20
    t = jnp.arange(2 * S, dtype=jnp.float32)[None] * 0.01
    sigma = jnp.concatenate([jnp.full((1, S), 10.0), jnp.full((1, S), 3.0)], axis=1)
    _, alpha, _ = composite(sigma, jnp.zeros((1, 2 * S, 3)), t, jnp.array([0.01]), jnp.zeros(3))
    assert float(alpha[0]) == pytest.approx(1.0 - np.exp(-10.0 * 0.2) * np.exp(-3.0 * 0.2), rel=1e-5)


@pytest.mark.parametrize("power", [1.0, 2.0])
def test_samples_follow_occupancy(power):
    cfg = NerfConfig.smoke(center=(0.0, 0.0, 0.0), half_size=1.0, occ_resolution=8,
                           occ_march_samples=64, n_samples=16, sample_power=power)
    bits = np.zeros((8, 8, 8), bool)
    bits[:, :, 2:4] = True  # slab z in [-0.5, 0.0)
    bits[:, :, 6] = True  # slab z in [0.5, 0.75)
    o = jnp.array([[0.1, 0.1, -3.0], [0.3, -0.2, 3.0], [5.0, 5.0, 5.0]])
    d = jnp.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    jit = jnp.array([0.3, 0.7, 0.5])
    t, delta, valid = sample_along_rays(jnp.asarray(bits), o, d, cfg, jit)
    assert list(np.asarray(valid)) == [True, True, False]
    for r in range(2):
        z = np.asarray(o[r, 2] + t[r] * d[r, 2])
        cell = np.floor((z + 1.0) / 0.25).astype(int)
        assert np.all(bits[0, 0, cell])  # every sample in an occupied cell
        assert np.all(np.diff(np.asarray(t[r])) > 0)  # in ray order
        # each sample stands for an equal share of the occupied chord: 0.5 + 0.25 = 0.75
        assert float(jnp.sum(delta[r])) == pytest.approx(0.75, rel=1e-5)
    # ray 0 enters the box at t = 2: the first slab starts at z = -0.5, i.e. t = 2.5
    assert float(t[0, 0]) >= 2.5 and float(t[0, -1]) < 3.75


def test_sampling_without_jitter_is_midpoint():
    cfg = NerfConfig.smoke(center=(0.0, 0.0, 0.0), half_size=1.0, occ_resolution=4,
                           occ_march_samples=8, n_samples=4)
    bits = jnp.ones((4, 4, 4), bool)
    t, delta, _ = sample_along_rays(bits, jnp.array([[0.1, 0.1, -2.0]]), jnp.array([[0.0, 0.0, 1.0]]),
                                    cfg, None)
    np.testing.assert_allclose(t[0], 1.0 + np.array([0.25, 0.75, 1.25, 1.75]), atol=1e-6)
    np.testing.assert_allclose(delta[0], 0.5, rtol=1e-6)


def test_skipping_empty_rays_changes_nothing():
    """render(skip_empty=True) evaluates the network on occupied rays only; the dense render of
    every ray is the oracle (same field, same cameras)."""
    import jax

    from opgen_jax.geometry import Cameras, Intrinsics, look_at
    from opgen_jax.nerf import init_field, render

    cfg = NerfConfig(center=(0.0, 0.0, 0.05), half_size=0.1, n_levels=4, log2_table_size=12,
                     base_resolution=8, finest_resolution=64, occ_resolution=16, n_samples=16,
                     occ_march_samples=32, background=(0.1, 0.2, 0.3))
    field = init_field(cfg, jax.random.key(3))
    # a random-weight field (non-trivial colours and densities), occupied only inside a ball
    table = field.params["params"]["hash_table"]
    params = {"params": {**field.params["params"], "hash_table": table * 2e4}}
    g = (np.arange(16) + 0.5) / 16 * 0.2 - 0.1
    xx, yy, zz = np.meshgrid(g, g, g, indexing="ij")
    ball = np.sqrt(xx**2 + yy**2 + zz**2) < 0.04
    field = field.replace(params=params, occ_bits=jnp.asarray(ball))
    eyes = np.array([[0.25, 0.0, 0.1], [0.0, -0.3, 0.2], [-0.2, 0.15, 0.05]], np.float32)
    poses = look_at(jnp.asarray(eyes), jnp.broadcast_to(jnp.asarray([0.0, 0.0, 0.05]), eyes.shape))
    cams = Cameras(poses=poses.wxyz_xyz, intrinsics=Intrinsics.from_fov(60.0, 24, 24))
    fast = [np.asarray(x) for x in render(field, cams, chunk=256, skip_empty=True)]
    dense = [np.asarray(x) for x in render(field, cams, chunk=256, skip_empty=False)]
    alpha = dense[2]
    assert 0.05 < (alpha > 1e-4).mean() < 0.7  # the test has rays of both kinds
    for a, b in zip(fast, dense, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-6)
    assert np.allclose(fast[0][alpha == 0], [0.1, 0.2, 0.3])  # empty rays are the background
