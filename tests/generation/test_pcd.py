"""`pcd`: back-projection lands on the true surface; splatting reproduces the input view."""

import jax
import numpy as np
import trimesh

from opgen_jax.generation import GenerationConfig, get_generator
from opgen_jax.generation.metrics import psnr
from opgen_jax.generation.pcd import back_project, remove_outliers, splat
from opgen_jax.generation.spiral import cameras_on_sphere
from opgen_jax.geometry import Cameras, Intrinsics, Views, look_at
from opgen_jax.world.render import build_scene, render
from tests.generation.scene import box_mesh

INTR = Intrinsics.from_fov(60, 48, 48)


def test_plane_back_projects_onto_the_plane():
    # camera 0.3 m above the plane z = 0.02 looking straight down: depth is 0.28 everywhere
    cams = Cameras(poses=np.asarray(look_at(np.array([[0.0, 0.0, 0.3]]), np.array([[0.0, 0.0, 0.0]])).wxyz_xyz), intrinsics=INTR)
    depth = np.full((1, 48, 48), 0.28, np.float32)
    views = Views(images=np.full((1, 48, 48, 3), 90, np.uint8), masks=np.ones((1, 48, 48), bool), cameras=cams, depth=depth)
    pts, cols = back_project(views)
    assert pts.shape == (48 * 48, 3)
    np.testing.assert_allclose(pts[:, 2], 0.02, atol=1e-6)
    half = 0.28 * np.tan(np.deg2rad(30))  # the footprint of a 60° field of view
    assert abs(np.abs(pts[:, 0]).max() - half * 47 / 48) < 1e-4


def test_box_points_lie_on_the_box_and_splat_back():
    box = box_mesh()
    scene = build_scene(box, device="cpu")
    cams = cameras_on_sphere(np.array([0, 0, 0.05]), 0.3, np.deg2rad([-100.0, -80.0]), np.deg2rad([35.0, 30.0]), INTR)
    views = render(scene, cams).to_views(cams)
    pts, cols = back_project(views)
    d = np.abs(trimesh.proximity.signed_distance(box, pts))
    assert np.quantile(d, 0.99) < 1e-3  # on the surface to float32 depth precision
    keep = remove_outliers(pts)
    assert keep.mean() > 0.9
    out = splat(pts[keep], cols[keep], cams, radius_px=1)
    m = views.masks
    cover = (out.masks & m).sum() / m.sum()
    assert cover > 0.97
    both = out.masks & m
    p = psnr(np.where(both[..., None], out.images, 0), np.where(both[..., None], views.images, 0))
    assert p.min() > 30, p  # covered pixels reproduce the input view


def test_outliers_are_removed():
    rng = np.random.default_rng(0)
    pts = np.concatenate([rng.normal(0, 0.01, (500, 3)), np.array([[0.5, 0.5, 0.5], [-0.4, 0.3, 0.2]])])
    keep = remove_outliers(pts, k=8, std_ratio=2.0)
    assert not keep[-2:].any() and keep[:500].mean() > 0.9


def test_zbuffer_nearest_point_wins():
    cams = Cameras(poses=np.asarray(look_at(np.array([[0.0, 0.0, 0.5]]), np.array([[0.0, 0.0, 0.0]])).wxyz_xyz), intrinsics=INTR)
    pts = np.array([[0.0, 0.0, 0.1], [0.0, 0.0, 0.2]])  # the second is nearer the camera
    cols = np.array([[255, 0, 0], [0, 255, 0]], np.uint8)
    out = splat(pts, cols, cams, radius_px=0)
    assert out.masks.sum() == 1
    np.testing.assert_array_equal(out.images[out.masks], [[0, 255, 0]])
    np.testing.assert_allclose(out.depth[out.masks], 0.3, atol=1e-6)


def test_generator_runs_through_registry():
    box = box_mesh()
    cams = cameras_on_sphere(np.array([0, 0, 0.05]), 0.3, np.deg2rad([-90.0]), np.deg2rad([35.0]), INTR)
    views = render(build_scene(box, device="cpu"), cams).to_views(cams)
    out = get_generator("pcd", GenerationConfig()).generate(views, cams, jax.random.key(0))
    assert out.images.shape == (1, 48, 48, 3) and (out.masks & views.masks).sum() > 0.95 * views.masks.sum()
