"""`policy.conv_impl=matmul`: the convolutions as patches times a matrix compute what
lax.conv_general_dilated computes (float64 oracle), the network's parameters and outputs are the
same under both, and so are a vmapped (grouped) loss and its gradients."""

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax import lax

from opgen_jax.errors import ConfigError
from opgen_jax.policy import PolicyConfig
from opgen_jax.policy.conv import conv_function, matmul_conv
from opgen_jax.policy.group import group_key
from opgen_jax.policy.model import make_net

# (input shape, window, strides, padding, input dilation, kernel dilation): every form the policy
# network uses (ResNet stem, 3x3 and strided 3x3, strided 1x1, the U-Net's k=5, k=3 s=2 and the
# transposed k=4 as an input-dilated convolution) and a few it does not (SAME, kernel dilation,
# negative padding, unequal strides).
CASES = [
    ((2, 30, 30, 3), (7, 7), (2, 2), [(3, 3), (3, 3)], None, None),
    ((2, 9, 9, 8), (3, 3), (1, 1), [(1, 1), (1, 1)], None, None),
    ((2, 9, 9, 8), (3, 3), (2, 2), [(1, 1), (1, 1)], None, None),
    ((2, 9, 9, 8), (1, 1), (2, 2), [(0, 0), (0, 0)], None, None),
    ((3, 16, 7), (5,), (1,), [(2, 2)], None, None),
    ((3, 16, 7), (3,), (2,), [(1, 1)], None, None),
    ((3, 8, 7), (4,), (1,), [(2, 2)], (2,), None),
    ((3, 8, 7), (3,), (1,), "SAME", None, (2,)),
    ((1, 9, 10, 4), (3, 2), (1, 2), [(-1, 2), (0, 1)], None, (2, 1)),
]


@pytest.mark.parametrize("shape,window,strides,padding,lhs_dil,rhs_dil", CASES)
def test_matmul_conv_equals_lax_float64(shape, window, strides, padding, lhs_dil, rhs_dil):
    with jax.enable_x64():
        rng = np.random.default_rng(len(shape) + sum(window))
        x = jnp.asarray(rng.normal(size=shape))
        k = jnp.asarray(rng.normal(size=(*window, shape[-1], 5)))
        dn = ("NHWC", "HWIO", "NHWC") if len(shape) == 4 else ("NWC", "WIO", "NWC")
        want = lax.conv_general_dilated(x, k, strides, padding, lhs_dilation=lhs_dil, rhs_dilation=rhs_dil,
                                        dimension_numbers=dn)
        got = matmul_conv(x, k, strides, padding, lhs_dilation=lhs_dil, rhs_dilation=rhs_dil, dimension_numbers=dn)
        assert got.shape == want.shape
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
        # and its gradient with respect to both operands
        f = lambda a, b, conv: jnp.sum(jnp.sin(conv(a, b, strides, padding, lhs_dilation=lhs_dil,  # noqa: E731
                                                    rhs_dilation=rhs_dil, dimension_numbers=dn)))
        for g, w in zip(jax.grad(f, (0, 1))(x, k, matmul_conv), jax.grad(f, (0, 1))(x, k, lax.conv_general_dilated), strict=True):
            np.testing.assert_allclose(g, w, rtol=1e-10, atol=1e-10)


def test_matmul_conv_vmaps_to_a_batched_matmul():
    """Over a model axis on which images and kernels are both batched, lax's convolution becomes
    one grouped convolution; the matmul form has no convolution at all, only a batched dot."""
    x = jnp.zeros((4, 2, 9, 9, 8))
    k = jnp.zeros((4, 3, 3, 8, 16))
    conv = lambda f: jax.vmap(lambda a, b: f(a, b, (1, 1), [(1, 1), (1, 1)],  # noqa: E731
                                             dimension_numbers=("NHWC", "HWIO", "NHWC")))
    lax_hlo = jax.jit(conv(lax.conv_general_dilated)).lower(x, k).as_text()
    mm_hlo = jax.jit(conv(matmul_conv)).lower(x, k).as_text()
    assert "feature_group_count = 4" in lax_hlo
    assert "convolution" not in mm_hlo and "dot_general" in mm_hlo


def test_matmul_conv_rejects_what_it_does_not_compute():
    x, k = jnp.zeros((1, 8, 8, 4)), jnp.zeros((3, 3, 2, 4))
    with pytest.raises(ValueError, match="feature_group_count"):
        matmul_conv(x, k, (1, 1), "SAME", dimension_numbers=("NHWC", "HWIO", "NHWC"), feature_group_count=2)
    with pytest.raises(ValueError, match="channels-last"):
        matmul_conv(jnp.zeros((1, 4, 8, 8)), jnp.zeros((4, 4, 3, 3)), (1, 1), "SAME",
                    dimension_numbers=("NCHW", "OIHW", "NCHW"))
    with pytest.raises(ValueError, match="conv impl"):
        conv_function("cudnn")


def test_flax_conv_transpose_is_the_input_dilated_conv():
    x = jnp.asarray(np.random.default_rng(0).normal(size=(2, 4, 6)), jnp.float32)
    ct = nn.ConvTranspose(3, (4,), strides=(2,), padding=((2, 2),))
    p = ct.init(jax.random.key(0), x)
    c = nn.Conv(3, (4,), padding=((2, 2),), input_dilation=(2,), conv_general_dilated=matmul_conv)
    np.testing.assert_allclose(c.apply(p, x), ct.apply(p, x), rtol=1e-5, atol=1e-6)


TINY = dict(image_size=32, crop_size=28, resnet_width=8, down_dims=(32, 64), diffusion_step_embed_dim=32,
            batch_size=16, warmup_steps=2, lr=1e-3, val_fraction=0.1, val_max_samples=64, num_steps=4,
            eval_every=2, steps_per_call=2)


def test_network_same_parameters_and_vmapped_gradients_under_both():
    """The same parameter tree (names and shapes: checkpoints interchange), and over a
    model axis of two parameter sets, as grouped training vmaps its step, the same loss and
    gradients under both forms."""
    cfgs = [PolicyConfig(**TINY, conv_impl=c) for c in ("lax", "matmul")]
    rng = np.random.default_rng(1)
    img = jnp.asarray(rng.uniform(-1, 1, size=(2, 3, 28, 28, 3)), jnp.float32)
    act = jnp.asarray(rng.normal(size=(2, 3, cfgs[0].pred_horizon, cfgs[0].action_dim)), jnp.float32)
    t = jnp.array([[0, 5, 50], [7, 1, 90]])
    nets = [make_net(c) for c in cfgs]
    shapes = [jax.eval_shape(n.init, jax.random.key(0), img[0], act[0], t[0]) for n in nets]
    assert jax.tree.structure(shapes[0]) == jax.tree.structure(shapes[1])
    assert [x.shape for x in jax.tree.leaves(shapes[0])] == [x.shape for x in jax.tree.leaves(shapes[1])]
    one = jax.jit(nets[0].init)(jax.random.key(0), img[0], act[0], t[0])
    # two models on the model axis: the second is the first perturbed
    params = jax.tree.map(lambda a: np.stack([a, a + 0.05 * rng.normal(size=a.shape).astype(a.dtype)]), one)

    def loss_and_grad(net):
        loss = lambda p, i, a, s: jnp.mean(jnp.square(net.apply(p, i, a, s) - a))  # noqa: E731
        return jax.jit(jax.vmap(jax.value_and_grad(loss)))(params, img, act, t)

    (l_lax, g_lax), (l_mm, g_mm) = (loss_and_grad(n) for n in nets)
    np.testing.assert_allclose(l_mm, l_lax, rtol=1e-5)
    assert abs(float(l_lax[0] - l_lax[1])) > 1e-4  # two different models, not one compared twice
    for a, b in zip(jax.tree.leaves(g_lax), jax.tree.leaves(g_mm), strict=True):
        np.testing.assert_allclose(b, a, rtol=1e-3, atol=1e-5 * float(np.abs(a).max() + 1e-12))
    assert max(float(jnp.abs(g).max()) for g in jax.tree.leaves(g_lax)) > 1e-4  # not all zeros


def test_conv_impl_is_validated_and_splits_groups():
    with pytest.raises(ConfigError, match="conv_impl"):
        PolicyConfig(**TINY, conv_impl="winograd")
    assert group_key(PolicyConfig(**TINY)) != group_key(PolicyConfig(**TINY, conv_impl="matmul"))
