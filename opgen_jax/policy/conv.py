"""Convolution as patches times a matrix, for the grouped training step (issue #17).

`jax.vmap` of `lax.conv_general_dilated` over a model axis on which both the images and the
kernels are batched lowers to one *grouped* convolution (`feature_group_count` = M), whose
weight-gradient kernels on cuDNN are far slower than M ordinary ones. Written as im2col followed
by `lax.dot_general`, the same layer vmaps into a batched matrix product (one cuBLAS batched GEMM),
and the patch extraction, whose kernel is not batched, folds the model axis into the batch.

No library provides this: flax's `nn.Conv` accepts a replacement for `lax.conv_general_dilated`
(its `conv_general_dilated` attribute) and this module is that replacement. It computes the same
function (tests compare it with `lax.conv_general_dilated` in float64); only the summation order
differs. Restricted to what the policy network uses: channels-last layouts, `feature_group_count`
= 1, any strides, padding, input dilation (the transposed convolution) and kernel dilation.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import jax.numpy as jnp
from jax import lax

__all__ = ["CONV_IMPLS", "conv_function", "matmul_conv"]

CONV_IMPLS = ("lax", "matmul")


def matmul_conv(lhs, rhs, window_strides: Sequence[int], padding, lhs_dilation=None, rhs_dilation=None,
                dimension_numbers=None, feature_group_count: int = 1, precision=None,
                preferred_element_type=None):
    """`lax.conv_general_dilated` for channels-last inputs, as patch extraction and one matmul.

    Args:
      lhs: (N, *spatial, C) input.
      rhs: (*window, C, O) kernel.
      window_strides, padding, lhs_dilation, rhs_dilation: as `lax.conv_general_dilated` (padding:
        "SAME", "VALID" or one (low, high) pair per spatial dimension).
      dimension_numbers: must describe channels-last input/output and a (*window, I, O) kernel,
        as flax passes them (e.g. ("NHWC", "HWIO", "NHWC")); lax's default (None) is channels
        first and is refused.
      feature_group_count: must be 1.

    Returns:
      (N, *out_spatial, O) output.
    """
    nd = lhs.ndim - 2
    if feature_group_count != 1:
        raise ValueError(f"matmul_conv supports feature_group_count=1 only, got {feature_group_count}")
    # None means lax's default (channels first), which this form does not compute
    dn = lax.conv_dimension_numbers(lhs.shape, rhs.shape, dimension_numbers)
    want = lax.ConvDimensionNumbers(lhs_spec=(0, nd + 1, *range(1, nd + 1)),
                                    rhs_spec=(nd + 1, nd, *range(nd)),
                                    out_spec=(0, nd + 1, *range(1, nd + 1)))
    if dn != want:
        raise ValueError(f"matmul_conv needs channels-last layouts, got {dimension_numbers}")
    window = rhs.shape[:nd]
    strides = tuple(window_strides)
    lhs_dil = tuple(lhs_dilation or (1,) * nd)
    rhs_dil = tuple(rhs_dilation or (1,) * nd)
    if isinstance(padding, str):
        dilated_in = [(s - 1) * d + 1 for s, d in zip(lhs.shape[1:-1], lhs_dil, strict=True)]
        dilated_win = [(w - 1) * d + 1 for w, d in zip(window, rhs_dil, strict=True)]
        padding = lax.padtype_to_pads(dilated_in, dilated_win, strides, padding)
    # padding and input dilation in one lax.pad (interior padding inserts the dilation's zeros;
    # a negative edge crops, as in lax.conv_general_dilated)
    zero = jnp.zeros((), lhs.dtype)
    x = lax.pad(lhs, zero, [(0, 0, 0), *((lo, hi, d - 1) for (lo, hi), d in zip(padding, lhs_dil, strict=True)), (0, 0, 0)])
    out = [(x.shape[1 + i] - (window[i] - 1) * rhs_dil[i] - 1) // strides[i] + 1 for i in range(nd)]
    cols = []
    for offs in itertools.product(*(range(w) for w in window)):  # row-major: matches rhs's (*window, C) order
        start = (0, *(o * d for o, d in zip(offs, rhs_dil, strict=True)), 0)
        limit = (x.shape[0], *(st + (n - 1) * s + 1 for st, n, s in zip(start[1:-1], out, strides, strict=True)), x.shape[-1])
        cols.append(lax.slice(x, start, limit, (1, *strides, 1)))
    patches = jnp.concatenate(cols, axis=-1) if len(cols) > 1 else cols[0]
    kernel = rhs.reshape(-1, rhs.shape[-1])
    return lax.dot_general(patches, kernel, (((patches.ndim - 1,), (0,)), ((), ())), precision=precision,
                           preferred_element_type=preferred_element_type)


def conv_function(impl: str):
    """flax `nn.Conv`'s `conv_general_dilated` for a `policy.conv_impl` name (None = flax's default)."""
    if impl not in CONV_IMPLS:
        raise ValueError(f"conv impl {impl!r}: must be one of {CONV_IMPLS}")
    return None if impl == "lax" else matmul_conv
