"""`hull`: carving contains the true surface, the mesh is watertight, symmetry trims the unseen back."""

import jax
import numpy as np
import pytest
import trimesh

from opgen_jax.generation import GenerationConfig, HullConfig, get_generator
from opgen_jax.generation.hull import estimate_center, hull_model, mirror_normal
from opgen_jax.generation.metrics import psnr
from opgen_jax.generation.spiral import cameras_on_sphere
from opgen_jax.geometry import Intrinsics
from opgen_jax.mesh import chamfer_distance
from opgen_jax.world.render import build_scene, render
from tests.generation.scene import box_mesh

INTR = Intrinsics.from_fov(60, 48, 48)
CENTER = np.array([0.0, 0.0, 0.05])


@pytest.fixture(scope="module")
def box_inputs():
    box = box_mesh()
    # five frames from the -y side, approaching: azimuth -110..-70, closer and higher as it goes
    az = np.deg2rad(np.linspace(-110, -70, 5))
    el = np.deg2rad(np.linspace(25, 45, 5))
    cams = [cameras_on_sphere(CENTER, r, a[None], e[None], INTR) for r, a, e in zip(np.linspace(0.32, 0.2, 5), az, el, strict=True)]
    from opgen_jax.geometry import Cameras

    cams = Cameras(poses=np.concatenate([np.asarray(c.poses) for c in cams]), intrinsics=INTR)
    return box, render(build_scene(box, device="cpu"), cams).to_views(cams)


def test_carve_contains_the_true_surface_and_is_watertight(box_inputs):
    box, views = box_inputs
    pts, _ = trimesh.sample.sample_surface(box, 4000, seed=0)
    for sym in ("none", "mirror_view"):
        m = hull_model(views, HullConfig(resolution=48, symmetry=sym, mask_margin_px=0.0, use_depth=True), center=CENTER,
                       device="cpu")
        assert m.contains(pts, raw=True).mean() >= 0.95
        assert m.contains(pts).mean() >= 0.95, sym  # the box is symmetric about the mirror plane
        assert m.mesh.is_watertight
        assert not m.contains(np.array([[0.0, 0.0, -0.01], [0.0, 0.0, 0.2]])).any()  # table, empty air
    cd = chamfer_distance(m.mesh, box)
    print(f"hull chamfer to the true box: {cd * 1000:.1f} mm")
    assert cd < 0.01


def test_symmetry_trims_the_unseen_back(box_inputs):
    box, views = box_inputs
    raw = hull_model(views, HullConfig(resolution=48, symmetry="none"), center=CENTER, device="cpu")
    sym = hull_model(views, HullConfig(resolution=48, symmetry="mirror_view"), center=CENTER, device="cpu")
    assert sym.occupancy.sum() < raw.occupancy.sum()
    assert chamfer_distance(sym.mesh, box) < chamfer_distance(raw.mesh, box)
    n = mirror_normal(views, CENTER, "mirror_view")
    np.testing.assert_allclose(n, [0.0, 1.0, 0.0], atol=0.02)  # views from -y look along +y
    np.testing.assert_allclose(mirror_normal(views, CENTER, "mirror_side"), [-1.0, 0.0, 0.0], atol=0.02)


def test_center_estimate_from_the_masks(box_inputs):
    _, views = box_inputs
    # seen from above, the box's top face lifts its silhouettes' centroids: a few mm, not a cm
    np.testing.assert_allclose(estimate_center(views), CENTER, atol=7e-3)


def test_renders_match_the_input_views(box_inputs):
    box, views = box_inputs
    g = get_generator("hull", GenerationConfig(hull=HullConfig(resolution=48)), device="cpu")
    out = g.generate(views, views.cameras, jax.random.key(0))
    both = out.masks & views.masks
    assert both.sum() > 0.9 * views.masks.sum()
    p = psnr(np.where(both[..., None], out.images, 0), np.where(both[..., None], views.images, 0))
    assert p.mean() > 25, p
