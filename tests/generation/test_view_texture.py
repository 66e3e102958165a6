"""View-dependent texturing from the input frames: exact at an input's pose, a convex blend between
inputs, the surface's own colour far from all of them; and, on the hull, closer to the inputs."""

import jax
import numpy as np
import pytest

from opgen_jax.generation import GenerationConfig, HullConfig, get_generator
from opgen_jax.generation.spiral import cameras_on_sphere
from opgen_jax.generation.view_texture import backproject, view_textured
from opgen_jax.geometry import Cameras, Intrinsics, Views
from opgen_jax.world.render import build_scene, render
from tests.generation.scene import CENTER, mug_mesh

INTR = Intrinsics.from_fov(60, 48, 48)


def _cams(az_deg, el_deg, r=0.25):
    cs = [cameras_on_sphere(CENTER, r, np.deg2rad([a]), np.deg2rad([e]), INTR) for a, e in zip(az_deg, el_deg, strict=True)]
    return Cameras(poses=np.concatenate([np.asarray(c.poses) for c in cs]), intrinsics=INTR)


@pytest.fixture(scope="module")
def scene():
    mesh = mug_mesh()
    sc = build_scene(mesh, table=False, device="cpu")
    inputs_cams = _cams([-100, -80, -60], [30, 35, 40])
    inputs = render(sc, inputs_cams).to_views(inputs_cams)
    return mesh, sc, inputs


def _grey_surface(sc, cams):
    """The true surface's geometry with a flat grey colour of its own (what a poor texture gives)."""
    out = render(sc, cams).to_views(cams)
    return Views(images=np.where(np.asarray(out.masks)[..., None], 128, np.asarray(out.images)).astype(np.uint8),
                 masks=out.masks, cameras=cams, depth=out.depth)


def test_backproject_inverts_the_projection(scene):
    from opgen_jax.generation.protocol import project

    _, sc, inputs = scene
    d = np.asarray(inputs.depth)
    X = backproject(d, np.asarray(inputs.cameras.poses), INTR)
    n, y, x = np.nonzero(d > 0)
    uv, z = project(X[0][d[0] > 0], np.asarray(inputs.cameras.poses)[:1], INTR)
    np.testing.assert_allclose(uv[0], np.stack([x[n == 0] + 0.5, y[n == 0] + 0.5], 1), atol=1e-6)
    np.testing.assert_allclose(z[0], d[0][d[0] > 0], rtol=1e-6)


def test_at_an_input_pose_the_view_is_that_input(scene):
    _, sc, inputs = scene
    q = Cameras(poses=np.asarray(inputs.cameras.poses)[1:2], intrinsics=INTR)
    out = view_textured(_grey_surface(sc, q), inputs, np.asarray(inputs.depth), erode_px=0)
    m = np.asarray(inputs.masks)[1]
    diff = np.abs(out[0].astype(int) - np.asarray(inputs.images)[1].astype(int))[m]
    # the same camera sees the same surface: its own pixels back, up to the pull of the inputs
    # 20 degrees away (weight exp(-2) each against 1)
    assert np.median(diff) <= 2 and np.mean(diff) < 6, (np.median(diff), diff.mean())


def test_far_from_every_input_the_surface_keeps_its_colour(scene):
    _, sc, inputs = scene
    q = _cams([100], [30])  # the opposite side: no input sees these points within 45 degrees
    own = _grey_surface(sc, q)
    out = view_textured(own, inputs, np.asarray(inputs.depth))
    np.testing.assert_array_equal(out, np.asarray(own.images))


def test_between_inputs_the_colour_is_a_blend_of_what_they_saw(scene):
    _, sc, inputs = scene
    q = _cams([-90], [32])
    own = _grey_surface(sc, q)
    out = view_textured(own, inputs, np.asarray(inputs.depth), sigma_deg=20.0, erode_px=0)
    true = render(sc, q).to_views(q)
    m = np.asarray(own.masks)[0]
    err_tex = np.abs(out[0].astype(int) - np.asarray(true.images)[0].astype(int))[m].mean()
    err_own = np.abs(np.asarray(own.images)[0].astype(int) - np.asarray(true.images)[0].astype(int))[m].mean()
    assert err_tex < 0.5 * err_own, (err_tex, err_own)
    assert (out[0][~m] == np.asarray(own.images)[0][~m]).all()  # the background is left alone


def test_hull_with_view_texture_reproduces_its_inputs_better(scene):
    _, sc, inputs = scene
    views = Views(images=inputs.images, masks=inputs.masks, cameras=inputs.cameras)
    errs = {}
    for tex in (False, True):
        g = get_generator("hull", GenerationConfig(hull=HullConfig(resolution=48, view_texture=tex)), device="cpu")
        out = g.generate(views, inputs.cameras, jax.random.key(0))
        both = np.asarray(out.masks) & np.asarray(inputs.masks)
        errs[tex] = np.abs(np.asarray(out.images).astype(int) - np.asarray(inputs.images).astype(int))[both].mean()
    assert errs[True] < 0.7 * errs[False], errs


@pytest.mark.parametrize("n_points", [7, 40_000])  # 40 000 > 32 767, OpenCV remap's limit per map axis
def test_bilinear_matches_a_float64_reference_for_any_number_of_points(n_points):
    from scipy.ndimage import map_coordinates

    from opgen_jax.generation.view_texture import _bilinear

    rng = np.random.default_rng(0)
    img = rng.uniform(0, 255, (16, 20, 3))
    uv = rng.uniform([0.5, 0.5], [19.5, 15.5], (n_points, 2))  # inside the pixel centres: no border
    got = _bilinear(img, uv)
    want = np.stack([map_coordinates(img[..., c], [uv[:, 1] - 0.5, uv[:, 0] - 0.5], order=1) for c in range(3)], -1)
    assert got.shape == (n_points, 3)
    np.testing.assert_allclose(got, want, atol=0.05)  # remap's fixed-point weights: 1/32 px


def test_the_table_behind_an_input_never_bleeds_into_the_object(scene):
    _, sc, inputs = scene
    green = np.where(np.asarray(inputs.masks)[..., None], np.asarray(inputs.images), np.uint8([0, 255, 0]))
    on_table = Views(images=green.astype(np.uint8), masks=inputs.masks, cameras=inputs.cameras, depth=inputs.depth)

    def excess(img):  # how much greener than grey: the table's colour
        img = img.astype(np.float64)
        return img[..., 1] - 0.5 * (img[..., 0] + img[..., 2])

    obj_max = max(excess(np.asarray(inputs.images)[k])[np.asarray(inputs.masks)[k]].max() for k in range(len(inputs)))
    q = _cams([-81], [35.5])  # near input 1, off its pixel grid: samples straddle the outline
    out = view_textured(_grey_surface(sc, q), on_table, np.asarray(inputs.depth), erode_px=0)
    m = np.asarray(_grey_surface(sc, q).masks)[0]
    assert excess(out[0])[m].max() <= obj_max + 2.0, (excess(out[0])[m].max(), obj_max)


@pytest.fixture(scope="module")
def hull_views(scene):
    """The sharp 48-voxel hull of the three inputs, with its own colours and depth, at the inputs,
    between them and opposite them; the same views with the outline moved to the input masks."""
    from opgen_jax.generation.hull import hull_model, render_hull
    from opgen_jax.generation.view_texture import view_silhouetted

    _, sc, inputs = scene
    model = hull_model(inputs, HullConfig(resolution=48), device="cpu")
    q = Cameras(poses=np.concatenate([np.asarray(inputs.cameras.poses), np.asarray(_cams([-90, 100], [32, 30]).poses)]),
                intrinsics=INTR)
    own = render_hull(model, q, background=(0.0, 0.0, 0.0), device="cpu")
    return q, own, view_silhouetted(own, inputs, background=(0.0, 0.0, 0.0), band_px=2)


def test_at_an_input_pose_the_silhouette_is_that_inputs_mask(scene, hull_views):
    _, sc, inputs = scene
    _, own, out = hull_views
    m_in = np.asarray(inputs.masks)
    m_own, m_out = np.asarray(own.masks)[:3], np.asarray(out.masks)[:3]
    # the smoothed hull misses or adds outline pixels at its own inputs; moved, it matches them
    assert (m_own ^ m_in).sum() > 20, (m_own ^ m_in).sum((1, 2))
    assert (m_out ^ m_in).sum() <= 2, (m_out ^ m_in).sum((1, 2))


def test_far_from_every_input_the_silhouette_is_the_surfaces_own(hull_views):
    _, own, out = hull_views
    np.testing.assert_array_equal(np.asarray(out.masks)[4], np.asarray(own.masks)[4])
    np.testing.assert_array_equal(np.asarray(out.images)[4], np.asarray(own.images)[4])


def test_the_moved_outline_keeps_views_consistent_and_changes_only_the_band(hull_views):
    import cv2

    _, own, out = hull_views
    m_own, m_out = np.asarray(own.masks), np.asarray(out.masks)
    d_out, img_out = np.asarray(out.depth), np.asarray(out.images)
    np.testing.assert_array_equal(m_out, d_out > 0)  # surface exactly where there is depth
    lost = m_own & ~m_out
    assert lost.any() and (m_out & ~m_own).any()  # the outline moved both ways
    assert (img_out[lost] == 0).all()  # lost pixels are the background
    k = np.ones((5, 5), np.uint8)
    for n in range(len(m_own)):
        m8 = m_own[n].astype(np.uint8)
        far = ~((cv2.dilate(m8, k) > 0) & ~(cv2.erode(m8, k) > 0))  # more than 2 px from the outline
        np.testing.assert_array_equal(m_out[n][far], m_own[n][far])
        np.testing.assert_array_equal(img_out[n][far], np.asarray(own.images)[n][far])


def test_hull_with_view_silhouette_is_nearer_the_true_views_next_to_inputs(scene):
    _, sc, inputs = scene
    views = Views(images=inputs.images, masks=inputs.masks, cameras=inputs.cameras)
    q = _cams([-98, -78, -62], [30, 35, 40])  # 2 degrees from the inputs (the outline's sigma: 3)
    true = render(sc, q).to_views(q)
    miss = {}
    for sil in (False, True):
        g = get_generator("hull", GenerationConfig(hull=HullConfig(resolution=48, view_texture=True, view_silhouette=sil)),
                          device="cpu")
        out = g.generate(views, q, jax.random.key(0))
        miss[sil] = int((np.asarray(out.masks) ^ np.asarray(true.masks)).sum())
    assert miss[True] < 0.5 * miss[False], miss
