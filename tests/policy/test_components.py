"""Policy building blocks against closed forms: noise schedule, DDIM spacing, EMA decay, step
embedding, normaliser, crops, network shapes, GroupNorm group counts."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from opgen_jax.errors import ConfigError
from opgen_jax.policy import PolicyConfig
from opgen_jax.policy.data import Normalizer, center_crop, colour_jitter, random_crop, to_unit_range
from opgen_jax.policy.diffusion import (
    NoiseSchedule,
    ddim_timesteps,
    ema_decay,
    q_sample,
    squaredcos_cap_v2_betas,
)
from opgen_jax.policy.encoder import ResNet18GN
from opgen_jax.policy.model import make_net
from opgen_jax.policy.trainer import init_params
from opgen_jax.policy.unet import ConditionalUnet1D, sinusoidal_embedding


def test_alphas_cumprod_closed_form():
    # prod_{j<=i} abar(t_{j+1}) / abar(t_j) telescopes to abar((i+1)/T) / abar(0) (float64),
    # except the last beta, which the cap 0.999 clips (abar(1) = 0).
    T = 100
    f = lambda t: math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2  # noqa: E731
    expected = np.array([f((i + 1) / T) / f(0) for i in range(T)])
    sched = NoiseSchedule(T)
    ac = np.asarray(sched.alphas_cumprod, np.float64)
    np.testing.assert_allclose(ac[:-1], expected[:-1], rtol=2e-6, atol=1e-7)
    betas = squaredcos_cap_v2_betas(T)
    assert betas[-1] == 0.999 and np.all(betas[:-1] < 0.999)
    np.testing.assert_allclose(ac[-1], expected[-2] * 0.001, rtol=1e-5)


def test_q_sample_variance_preserving():
    sched = NoiseSchedule(100)
    x0 = jnp.ones((3, 4, 7))
    noise = jnp.full((3, 4, 7), 2.0)
    t = jnp.array([0, 50, 99])
    out = np.asarray(q_sample(sched, x0, noise, t))
    ab = np.asarray(sched.alphas_cumprod)[[0, 50, 99]]
    np.testing.assert_allclose(out[:, 0, 0], np.sqrt(ab) + 2 * np.sqrt(1 - ab), rtol=1e-6)


def test_ddim_timesteps_leading_spacing():
    assert ddim_timesteps(100, 16).tolist() == list(range(90, -1, -6))
    assert ddim_timesteps(100, 100).tolist() == list(range(99, -1, -1))


def test_ema_decay_schedule():
    steps = np.array([0, 1, 2, 10, 1000, 10**8])
    got = np.asarray(ema_decay(jnp.asarray(steps)))
    s = np.maximum(0, steps - 1).astype(np.float64)
    want = np.where(s <= 0, 0.0, np.clip(1 - (1 + s) ** -0.75, 0.0, 0.9999))
    np.testing.assert_allclose(got, want, rtol=1e-6)
    assert got[-1] == pytest.approx(0.9999)


def test_sinusoidal_embedding_formula():
    t = jnp.array([0.0, 3.0, 99.0])
    emb = np.asarray(sinusoidal_embedding(t, 8))
    w = np.exp(-np.log(10000.0) * np.arange(4) / 3)
    want = np.concatenate([np.sin(np.outer([0, 3, 99], w)), np.cos(np.outer([0, 3, 99], w))], 1)
    np.testing.assert_allclose(emb, want, rtol=1e-5, atol=1e-5)


def test_normalizer_range_and_zero_range_guard():
    amin = np.array([-2.0, 0.0, 5.0])
    amax = np.array([2.0, 1.0, 5.0])  # last dim constant
    n = Normalizer.from_min_max(amin, amax)
    a = jnp.array([[-2.0, 0.0, 5.0], [2.0, 1.0, 5.0], [0.0, 0.5, 5.0]])
    x = np.asarray(n.normalize(a))
    np.testing.assert_allclose(x, [[-1, -1, 0], [1, 1, 0], [0, 0, 0]], atol=1e-6)
    np.testing.assert_allclose(np.asarray(n.unnormalize(jnp.asarray(x))), a, atol=1e-6)


def test_crops_and_scaling():
    img = jnp.arange(64 * 64 * 3, dtype=jnp.int32).reshape(64, 64, 3)
    c = center_crop(img, 58)
    assert c.shape == (58, 58, 3) and int(c[0, 0, 0]) == int(img[3, 3, 0])
    for seed in range(5):
        r = random_crop(img, jax.random.PRNGKey(seed), 58)
        y, x = divmod(int(r[0, 0, 0]) // 3, 64)
        assert 0 <= y <= 6 and 0 <= x <= 6
        np.testing.assert_array_equal(r, img[y:y + 58, x:x + 58])
    u = to_unit_range(jnp.array([0, 255], jnp.uint8))
    np.testing.assert_allclose(u, [-1.0, 1.0])


def test_colour_jitter_keeps_black_and_range():
    rng = np.random.default_rng(0)
    img = jnp.asarray(rng.uniform(0, 1, (16, 16, 3)), jnp.float32).at[:8].set(0.0)  # top: background
    np.testing.assert_allclose(colour_jitter(img, jax.random.PRNGKey(0), 0.0), img, atol=1e-6)
    outs = [np.asarray(colour_jitter(img, jax.random.PRNGKey(s), 0.3)) for s in range(8)]
    for o in outs:
        assert o.shape == img.shape and o.min() >= 0.0 and o.max() <= 1.0
        np.testing.assert_array_equal(o[:8], 0.0)  # the segmented background stays exactly black
    np.testing.assert_array_equal(outs[0], np.asarray(colour_jitter(img, jax.random.PRNGKey(0), 0.3)))
    # a real change of appearance, bounded by the strength: mean |change| of the object pixels
    change = [np.abs(o[8:] - np.asarray(img[8:])).mean() for o in outs]
    assert 0.02 < np.mean(change) < 0.3, change
    # brightness alone (a grey image has no saturation or cast effect beyond the gain): within
    # the gain bounds before the gamma, so the mean stays within (0.5 * 0.7 * 0.85) ** 1.16 .. 1
    grey = jnp.full((4, 4, 3), 0.5, jnp.float32)
    for s in range(8):
        m = float(colour_jitter(grey, jax.random.PRNGKey(s), 0.3).mean())
        assert (0.5 * 0.7 * 0.85) ** 1.17 <= m <= min(1.0, (0.5 * 1.3 * 1.15) ** (1 / 1.17))


def test_default_network_shapes_and_groupnorm():
    cfg = PolicyConfig()  # the paper's sizes; eval_shape only (no compile)
    net = make_net(cfg)
    img = jax.ShapeDtypeStruct((2, 58, 58, 3), jnp.float32)
    act = jax.ShapeDtypeStruct((2, 4, 7), jnp.float32)
    t = jax.ShapeDtypeStruct((2,), jnp.int32)
    params = jax.eval_shape(net.init, jax.random.PRNGKey(0), img, act, t)
    out = jax.eval_shape(net.apply, params, img, act, t)
    assert out.shape == (2, 4, 7)
    feats = jax.eval_shape(lambda p, x: net.apply(p, x, method="encode"), params, img)
    assert feats.shape == (2, 512)
    enc = params["params"]["encoder"]
    # torchvision ResNet18 has 11.18M parameters without the fc head (11,689,512 - 513,000).
    n_enc = sum(int(np.prod(x.shape)) for x in jax.tree.leaves(enc))
    assert n_enc == 11_689_512 - 513_000
    assert ResNet18GN().width == 64
    unet = params["params"]["unet"]
    assert unet["down0_0"]["_Conv1dBlock_0"]["Conv_0"]["kernel"].shape == (5, 7, 256)
    assert unet["mid_0"]["_Conv1dBlock_0"]["Conv_0"]["kernel"].shape == (5, 1024, 1024)
    assert unet["up0_0"]["_Conv1dBlock_0"]["Conv_0"]["kernel"].shape == (5, 2048, 512)
    assert unet["final_conv"]["kernel"].shape == (1, 256, 7)


def test_init_params_pytorch_default():
    p = init_params(ConditionalUnet1D((16, 32), 5, 8, 16), jax.random.PRNGKey(0),
                    jnp.zeros((1, 4, 7)), jnp.zeros((1,)), jnp.zeros((1, 10)))["params"]
    k = np.asarray(p["mid_0"]["_Conv1dBlock_0"]["Conv_0"]["kernel"])  # fan_in = 5 * 32
    b = np.asarray(p["mid_0"]["_Conv1dBlock_0"]["Conv_0"]["bias"])
    bound = 1 / np.sqrt(5 * 32)
    assert np.abs(k).max() <= bound and np.abs(k).max() > 0.9 * bound
    assert np.abs(b).max() <= bound and np.std(k) == pytest.approx(bound / np.sqrt(3), rel=0.1)
    gn = p["mid_0"]["_Conv1dBlock_0"]["GroupNorm_0"]
    np.testing.assert_array_equal(gn["scale"], 1.0)
    np.testing.assert_array_equal(gn["bias"], 0.0)


def test_groupnorm_group_count():
    from opgen_jax.policy.encoder import gn_groups

    assert [gn_groups(c) for c in (64, 128, 256, 512, 8)] == [4, 8, 16, 32, 1]


def test_tiny_unet_forward_and_cond_dependence():
    unet = ConditionalUnet1D((16, 32), 5, 8, 16)
    x = jax.random.normal(jax.random.PRNGKey(0), (3, 4, 7))
    t = jnp.array([1, 50, 99])
    cond = jax.random.normal(jax.random.PRNGKey(1), (3, 10))
    p = init_params(unet, jax.random.PRNGKey(2), x, t, cond)
    y = unet.apply(p, x, t, cond)
    assert y.shape == (3, 4, 7) and y.dtype == jnp.float32
    y2 = unet.apply(p, x, t, cond + 1.0)
    assert not np.allclose(y, y2)  # FiLM actually conditions


def test_config_validation():
    with pytest.raises(ConfigError, match="policy.down_dims"):
        PolicyConfig(down_dims=(30, 64))
    with pytest.raises(ConfigError, match="policy.crop_size"):
        PolicyConfig(crop_size=80)
    with pytest.raises(ConfigError, match="policy.colour_jitter"):
        PolicyConfig(colour_jitter=1.5)
    with pytest.raises(ConfigError, match="unknown policy option"):
        PolicyConfig.from_dict({"lr": 1e-4, "learning_rate": 1})
    assert PolicyConfig.from_dict(PolicyConfig().to_dict()) == PolicyConfig()
