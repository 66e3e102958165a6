"""experiments/diagnostics/crop_probe.py on a few real GT views: what it renders and what its errors mean."""

from __future__ import annotations

import sys
from pathlib import Path

import jax
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments" / "diagnostics"))
import crop_probe  # noqa: E402


def test_the_views_scatter_sideways_and_without_a_crop_both_errors_agree():
    x, y = crop_probe.views("mug", 48, 3.0, seed=0)
    assert x.shape == (48, 64, 64, 3) and x.dtype == np.uint8 and y.shape == (48, 2)
    assert np.linalg.norm(y, axis=1).max() <= 3.0 + 1e-6 and np.abs(y).max() > 1.0
    assert len({im.tobytes() for im in x}) == 48  # every pose gives its own view
    x2, y2 = crop_probe.views("mug", 48, 3.0, seed=0)
    np.testing.assert_array_equal(y, y2)  # seeded
    np.testing.assert_array_equal(x, x2)
    xr, yr = crop_probe.views("mug", 48, 3.0, seed=0, rot_deg=5.0)  # the same offsets, the EEF turned
    np.testing.assert_array_equal(yr, y)
    assert all((a != b).any() for a, b in zip(xr, x, strict=True))
    r64 = crop_probe.probe(x[:40], y[:40], x[40:], y[40:], crop=64, width=4, steps=3, batch=8, key=jax.random.key(0))
    assert r64["err_random_crop_median_cm"] == r64["err_median_cm"]  # one placement only: the same images
    assert np.isfinite([r64["err_median_cm"], r64["final_train_mse"]]).all()
    base = np.median(np.linalg.norm(y[40:] - y[40:].mean(0), axis=1))
    assert abs(r64["baseline_median_cm"] - base) < 1e-6 and base > 0.5
