"""The object centre from the demo's masks: exact on a sphere, near the truth on a task's demo."""

import numpy as np
import pytest
import trimesh

from opgen_jax.errors import DemoError
from opgen_jax.generation import GenerationConfig
from opgen_jax.generation.centre import demo_object_center, estimate_object_center
from opgen_jax.generation.spiral import cameras_on_sphere
from opgen_jax.generation.stage import generation_inputs, uses_depth
from opgen_jax.geometry import Cameras, Intrinsics
from opgen_jax.world.render import build_scene, render
from tests.generation.scene import CENTER, mug_demo

INTR = Intrinsics.from_fov(60, 48, 48)


def _sphere_views(centre, az_deg, el_deg, radius=0.3):
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.04)
    sphere.apply_translation(centre)
    cams = [cameras_on_sphere(centre, radius, np.deg2rad([a]), np.deg2rad([e]), INTR) for a, e in zip(az_deg, el_deg, strict=True)]
    # aim off-centre: the object need not sit at the image centre for the estimate to find it
    poses = np.concatenate([np.asarray(c.poses) for c in cams])
    poses[:, 4:7] += np.array([0.02, -0.01, 0.015])
    cams = Cameras(poses=poses.astype(np.float32), intrinsics=INTR)
    return render(build_scene(sphere, table=False, device="cpu"), cams).to_views(cams)


def test_sphere_centre_from_the_masks():
    centre = np.array([0.03, -0.02, 0.06])
    views = _sphere_views(centre, np.linspace(-120, -60, 5), np.linspace(20, 50, 5))
    est = estimate_object_center(views)
    print(f"sphere centre error: {np.linalg.norm(est - centre) * 1000:.2f} mm")
    assert np.linalg.norm(est - centre) < 2e-3


def test_parallel_rays_are_an_error():
    views = _sphere_views(np.zeros(3), [-90.0, -90.0], [30.0, 30.0])
    with pytest.raises(DemoError, match="parallel"):
        estimate_object_center(views)


def test_demo_centre_ignores_the_recorded_attribute():
    demo = mug_demo()
    est = demo_object_center(demo)
    moved = demo.replace(object_center=np.asarray(demo.object_center) + 0.05)
    np.testing.assert_array_equal(demo_object_center(moved), est)
    print(f"mug demo centre error: {np.linalg.norm(est - CENTER) * 100:.2f} cm")
    assert np.linalg.norm(est - CENTER) < 0.025


def test_only_depth_generators_get_depth():
    demo = mug_demo()
    assert demo.depth is not None
    for name, expect in (("hull", False), ("partial", False), ("external", False), ("oracle", False), ("pcd", True)):
        cfg = GenerationConfig(generator=name, n_queries=4)
        assert uses_depth(cfg) is expect
        assert (generation_inputs(demo, cfg)[1].depth is not None) is expect, name
    cfg = GenerationConfig(generator="hull", n_queries=4)
    cfg.hull.use_depth = True  # the documented RGB-D option
    assert generation_inputs(demo, cfg)[1].depth is not None
