"""DDIM (16 steps) on a learned denoiser reproduces the two modes of a 1-D bimodal distribution."""

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import optax

from opgen_jax.policy.diffusion import NoiseSchedule, ddim_sample, q_sample
from opgen_jax.policy.trainer import init_params
from opgen_jax.policy.unet import sinusoidal_embedding

MODES = (-0.5, 0.5)
WEIGHT_LEFT = 0.3


class _Denoiser(nn.Module):
    @nn.compact
    def __call__(self, x, t):  # x (B, 1, 1), t (B,)
        h = jnp.concatenate([x[:, 0], sinusoidal_embedding(t, 32)], -1)
        for _ in range(3):
            h = jax.nn.mish(nn.Dense(128)(h))
        return nn.Dense(1)(h)[:, None, :]


def test_ddim_reproduces_bimodal_modes():
    sched = NoiseSchedule(100)
    net = _Denoiser()
    key = jax.random.PRNGKey(0)
    k_init, k_train, k_sample = jax.random.split(key, 3)
    params = init_params(net, k_init, jnp.zeros((1, 1, 1)), jnp.zeros((1,), jnp.int32))
    tx = optax.adam(optax.cosine_decay_schedule(2e-3, 3000))
    opt = tx.init(params)

    def step(carry, k):
        params, opt = carry
        k_mode, k_noise, k_t = jax.random.split(k, 3)
        left = jax.random.uniform(k_mode, (512,)) < WEIGHT_LEFT
        x0 = jnp.where(left, MODES[0], MODES[1])[:, None, None]
        noise = jax.random.normal(k_noise, x0.shape)
        t = jax.random.randint(k_t, (512,), 0, 100)

        def loss_fn(p):
            return jnp.mean((net.apply(p, q_sample(sched, x0, noise, t), t) - noise) ** 2)

        loss, g = jax.value_and_grad(loss_fn)(params)
        upd, opt = tx.update(g, opt, params)
        return (optax.apply_updates(params, upd), opt), loss

    (params, _), losses = jax.jit(lambda c, ks: jax.lax.scan(step, c, ks))(
        (params, opt), jax.random.split(k_train, 3000))
    assert float(losses[-200:].mean()) < float(losses[:200].mean())

    x = ddim_sample(lambda x, t: net.apply(params, x, t), sched, (4000, 1, 1), k_sample, 16)
    x = np.asarray(x).ravel()
    near_left = np.mean(np.abs(x - MODES[0]) < 0.15)
    near_right = np.mean(np.abs(x - MODES[1]) < 0.15)
    between = np.mean(np.abs(x) < 0.25)
    assert abs(near_left - WEIGHT_LEFT) < 0.06, near_left
    assert abs(near_right - (1 - WEIGHT_LEFT)) < 0.06, near_right
    assert between < 0.03, between
    assert near_left + near_right > 0.95
