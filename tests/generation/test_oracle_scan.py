"""Registry, `oracle` (level 0 = GT, monotone degradation), `scan`, `partial`."""

import jax
import numpy as np
import pytest

from opgen_jax.errors import ConfigError
from opgen_jax.generation import (
    GenerationConfig,
    OracleConfig,
    ScanConfig,
    generator_names,
    get_generator,
)
from opgen_jax.generation.metrics import psnr
from opgen_jax.generation.spiral import ring_scan, spiral_queries
from opgen_jax.geometry import Intrinsics, Views
from opgen_jax.world.render import build_scene, render
from tests.generation.scene import CENTER, mug_task

INTR = Intrinsics.from_fov(60, 32, 32)


def _queries(n=12):
    return spiral_queries(CENTER, 0.22, n, turns=2, intrinsics=INTR)


def _dummy_inputs():
    q = _queries(2)
    return Views(images=np.zeros((2, 32, 32, 3), np.uint8), masks=np.zeros((2, 32, 32), bool), cameras=q)


def test_registry_names_and_errors():
    assert {"oracle", "scan", "hull", "external", "partial", "pcd"} <= set(generator_names())
    with pytest.raises(ConfigError, match="unknown generator 'nope'.*external.*hull.*oracle"):
        get_generator("nope", GenerationConfig())
    with pytest.raises(ConfigError, match="pass the task"):
        get_generator("oracle", GenerationConfig())


def test_oracle_level0_is_the_gt_render():
    task = mug_task()
    q = _queries()
    out = get_generator("oracle", GenerationConfig(), task=task, device="cpu").generate(_dummy_inputs(), q, jax.random.key(0))
    ref = render(build_scene(task.mesh, device="cpu"), q)
    np.testing.assert_array_equal(out.images, ref.rgb)
    np.testing.assert_array_equal(out.masks, ref.mask)
    assert out.cameras is q


def test_oracle_degradation_is_monotone():
    task = mug_task()
    q = _queries()
    gt = render(build_scene(task.mesh, device="cpu"), q).rgb
    scores = []
    for level in (0.0, 0.5, 1.0, 2.0, 4.0):
        cfg = GenerationConfig(oracle=OracleConfig(level=level))
        out = get_generator("oracle", cfg, task=task, device="cpu").generate(_dummy_inputs(), q, jax.random.key(3))
        scores.append(psnr(out.images, gt).mean())
    assert scores[0] == 100.0
    assert all(a > b for a, b in zip(scores, scores[1:], strict=False)), scores
    # each kind of degradation alone also lowers the PSNR
    for kind in ("blur_sigma", "noise_std", "color_shift", "jitter_deg", "jitter_m"):
        zeroed = {k: 0.0 for k in ("blur_sigma", "noise_std", "color_shift", "jitter_deg", "jitter_m") if k != kind}
        cfg = GenerationConfig(oracle=OracleConfig(level=1.0, **zeroed))
        out = get_generator("oracle", cfg, task=task, device="cpu").generate(_dummy_inputs(), q, jax.random.key(3))
        assert psnr(out.images, gt).mean() < 45, kind


def test_scan_returns_its_own_hemisphere():
    task = mug_task()
    cfg = GenerationConfig(scan=ScanConfig(n_rings=2, per_ring=6))
    g = get_generator("scan", cfg, task=task, device="cpu")
    assert not g.any_pose
    out = g.generate(_dummy_inputs(), _queries(), jax.random.key(0))
    assert out.images.shape == (12, 32, 32, 3)
    ref = ring_scan(CENTER, 0.22, n_rings=2, per_ring=6, elevation_deg=(10, 75), intrinsics=INTR)
    np.testing.assert_allclose(np.asarray(out.cameras.poses), np.asarray(ref.poses), atol=1e-5)
    assert out.masks.mean() > 0.05


def test_partial_returns_the_inputs():
    inp = _dummy_inputs()
    g = get_generator("partial", GenerationConfig())
    assert g.generate(inp, _queries(), jax.random.key(0)) is inp and not g.any_pose
