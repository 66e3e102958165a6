"""Fit a field to an analytic sphere (exact numpy renders): held-out PSNR, masks, depth, I/O, mesh."""

from __future__ import annotations

import json

import jax
import numpy as np
import pytest
import trimesh

from opgen_jax.errors import CheckpointError
from opgen_jax.mesh import chamfer_distance, extract_mesh, mesh_report
from opgen_jax.nerf import (
    NerfConfig,
    density,
    fit,
    load_field,
    ray_data,
    render,
    save_field,
    to_uint8,
    train_chunk,
    train_init,
)
from tests.nerf.sphere_scene import CENTER, RADIUS, psnr, render_sphere, spiral_cameras

pytestmark = pytest.mark.slow  # one shared CPU fit, ~30 s on an idle 2-core machine

RES = 16
# Stated thresholds (smoke preset, 300 steps of 1024 rays x 16 samples on CPU):
PSNR_MIN = 26.0  # dB on held-out views from a rotated spiral
MASK_IOU_MIN = 0.95
DEPTH_TOL = 0.01  # m, mean |depth - GT| on object pixels (sphere radius 0.05 m)
CHAMFER_TOL = 0.003  # m, fitted-field mesh vs the true sphere


def _cfg(**kw) -> NerfConfig:
    return NerfConfig.smoke(center=tuple(CENTER), half_size=0.08, batch_rays=1024, n_samples=16,
                            n_steps=300, steps_per_chunk=50, **kw)


@pytest.fixture(scope="module")
def scene():
    train = render_sphere(spiral_cameras(40, RES))
    test = render_sphere(spiral_cameras(8, RES, phase=1.0, radius=0.28))
    field = fit(train, _cfg(), jax.random.key(0), progress=False)
    rgb, depth, alpha = render(field, test.cameras)
    return dict(train=train, test=test, field=field, rgb=np.asarray(rgb), depth=np.asarray(depth),
                alpha=np.asarray(alpha))


def test_heldout_psnr(scene):
    gt = np.asarray(scene["test"].images, np.float32) / 255.0
    assert scene["rgb"].shape == (8, RES, RES, 3)
    assert psnr(scene["rgb"], gt) >= PSNR_MIN
    u8 = to_uint8(scene["rgb"])
    assert u8.dtype == np.uint8 and psnr(u8 / 255.0, gt) >= PSNR_MIN


def test_alpha_matches_masks_and_depth(scene):
    m = np.asarray(scene["test"].masks)
    a = scene["alpha"] > 0.5
    assert (a & m).sum() / (a | m).sum() >= MASK_IOU_MIN
    both = a & m
    err = np.abs(scene["depth"] - np.asarray(scene["test"].depth))[both].mean()
    assert err < DEPTH_TOL
    assert np.all(scene["depth"][~a] == 0.0)


def test_occupancy_grid_tightens(scene):
    f = scene["field"]
    frac = float(np.mean(np.asarray(f.occ_bits)))
    # sphere fills 4/3 pi r^3 / (2h)^3 = 12.8% of the box; dilation by one cell adds a shell
    assert 0.128 < frac < 0.4
    inside = np.asarray(density(f, np.asarray([CENTER, CENTER + [0, 0, 0.03]])))
    outside = np.asarray(density(f, np.asarray([CENTER + [0.07, 0.07, 0.0], CENTER + [0, 0, 0.075]])))
    assert inside.min() > 100 * max(outside.max(), 1e-3)
    assert float(density(f, np.asarray([[1.0, 1.0, 1.0]]))[0]) == 0.0  # outside the box


def test_save_load_roundtrip(scene, tmp_path):
    f = scene["field"]
    path = save_field(f, tmp_path / "nerf")
    save_field(f, tmp_path / "nerf")  # overwriting replaces atomically
    assert sorted(p.name for p in tmp_path.iterdir()) == ["nerf"]
    g = load_field(path)
    assert g.cfg == f.cfg
    jax.tree.map(np.testing.assert_array_equal, f.params, g.params)
    np.testing.assert_array_equal(f.occ_bits, g.occ_bits)
    rgb, _, _ = render(g, scene["test"].cameras)
    np.testing.assert_array_equal(np.asarray(rgb), scene["rgb"])


def test_load_errors(scene, tmp_path):
    with pytest.raises(CheckpointError, match="no radiance-field checkpoint"):
        load_field(tmp_path / "missing")
    path = save_field(scene["field"], tmp_path / "nerf")
    meta = json.loads((path / "nerf_config.json").read_text())
    meta["config"]["log2_table_size"] += 1
    (path / "nerf_config.json").write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match="does not match"):
        load_field(path)
    (path / "nerf_config.json").write_text("{not json")
    with pytest.raises(CheckpointError, match="not a valid nerf config"):
        load_field(path)


def test_mesh_of_fitted_sphere(scene):
    mesh = extract_mesh(scene["field"], resolution=64)
    rep = mesh_report(mesh)
    assert rep.is_watertight and rep.n_faces > 500
    truth = trimesh.creation.icosphere(subdivisions=4, radius=RADIUS)
    truth.apply_translation(CENTER)
    assert chamfer_distance(mesh, truth, n=5000) < CHAMFER_TOL
    assert mesh.visual.vertex_colors.shape == (len(mesh.vertices), 4)


def test_training_is_deterministic(scene):
    cfg = _cfg()
    data = ray_data(scene["train"], cfg)
    a, _ = train_chunk(train_init(cfg, jax.random.key(1)), data, 50)
    b, _ = train_chunk(train_init(cfg, jax.random.key(1)), data, 50)
    jax.tree.map(np.testing.assert_array_equal, a.params, b.params)
