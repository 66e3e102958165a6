"""The object centre from the demo's masks: exact on a sphere, near the truth on a task's demo."""

import numpy as np
import pytest
import trimesh

from opgen_jax.errors import DemoError
from opgen_jax.generation import GenerationConfig
from opgen_jax.generation.centre import (
    box_masks,
    demo_center_axis,
    demo_object_center,
    estimate_object_center,
)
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


def test_atg_centre_truth_is_for_truth_reading_methods_only(tmp_path):
    """`atg.centre=truth`: the planning task's centre is the task's true one, for `ub` (and the
    oracle generator) only; the default is the demo's estimate; every other method is refused;
    the default leaves the ATG stage's cache key as it was."""
    from opgen_jax.compose import compose_config
    from opgen_jax.errors import ConfigError
    from opgen_jax.pipeline import Pipeline
    from opgen_jax.rundir import RunDir
    from opgen_jax.validate import validate_config

    def planned_centre(overrides, name):
        cfg = compose_config(["preset=smoke", "device=cpu", *overrides])
        validate_config(cfg)
        pipe = Pipeline(cfg, RunDir(tmp_path / name), log=lambda _: None)
        demo = pipe.demo()
        return pipe.planning_task(demo, mesh=pipe.task.mesh).object_center, pipe

    truth, pipe = planned_centre(["method=ub", "atg.centre=truth"], "ub_truth")
    est, pipe_est = planned_centre(["method=ub"], "ub")
    np.testing.assert_array_equal(truth, pipe.task.object_center)
    np.testing.assert_array_equal(est, pipe_est.object_center())
    assert np.linalg.norm(est - truth) > 1e-3  # the estimate is not the truth (mug: ~2 cm)
    assert pipe.keys["atg"] != pipe_est.keys["atg"]
    assert "centre" not in compose_config(["preset=smoke"]).atg.cache_key_part()
    for bad in (["atg.centre=truth"], ["method=spartn", "atg.centre=truth"]):
        with pytest.raises(ConfigError, match="reads the true object"):
            validate_config(compose_config(["preset=smoke", *bad]))
    with pytest.raises(ConfigError, match="atg.centre"):
        validate_config(compose_config(["preset=smoke", "method=ub", "atg.centre=middle"]))


def _l_shape_views(az_deg, el_deg, radius=0.3):
    """An L of two boxes (the bar's mass off the bounding box's centre) and its rendered views."""
    parts = [trimesh.creation.box((0.10, 0.03, 0.03)), trimesh.creation.box((0.03, 0.03, 0.08))]
    parts[0].apply_translation([0.0, 0.0, -0.025])
    parts[1].apply_translation([0.035, 0.0, 0.03])
    obj = trimesh.util.concatenate(parts)
    box_centre = obj.bounds.mean(axis=0)
    cams = [cameras_on_sphere(box_centre, radius, np.deg2rad([a]), np.deg2rad([e]), INTR)
            for a, e in zip(az_deg, el_deg, strict=True)]
    cams = Cameras(poses=np.concatenate([np.asarray(c.poses) for c in cams]).astype(np.float32), intrinsics=INTR)
    return render(build_scene(obj, table=False, device="cpu"), cams).to_views(cams), box_centre


def test_box_centre_rays_find_the_box_centre_of_an_asymmetric_object():
    """Around an L, rays through the masks' centroids meet near the middle of its silhouettes, off
    the bounding box's centre; rays through the masks' box centres meet nearer the box centre (not
    on it: the L's silhouettes' extremes are not all the box's corners, and the views are
    perspective). Measured: 22.0 mm against 11.8 mm."""
    views, box_centre = _l_shape_views(np.linspace(-150, -30, 7), np.linspace(15, 45, 7))
    centroid = estimate_object_center(views)
    boxed = estimate_object_center(views.replace(masks=box_masks(views.masks)))
    e_c, e_b = np.linalg.norm(centroid - box_centre), np.linalg.norm(boxed - box_centre)
    print(f"L: centroid rays {e_c * 1000:.1f} mm, box rays {e_b * 1000:.1f} mm from the box centre")
    assert e_b < 0.015 and e_b < 0.6 * e_c


def test_box_masks_fill_each_mask_to_its_box():
    m = np.zeros((3, 6, 7), bool)
    m[0, 1, 2] = m[0, 4, 5] = True  # two pixels: their box is rows 1-4, columns 2-5
    m[2, 2:4, 1] = True
    out = box_masks(m)
    assert out[0].sum() == 16 and out[0, 1:5, 2:6].all()
    assert not out[1].any()  # an empty mask stays empty
    np.testing.assert_array_equal(out[2], m[2])  # a filled box is its own box


def test_demo_axis_is_the_demos_viewing_direction():
    """The demo approaches from one side: the rays fix the centre least along the direction the
    camera looks from, and the box-ray estimate moves along it."""
    demo = mug_demo()
    last = int(demo.bottleneck_index)
    cams = np.asarray(demo.cam_poses[: last + 1], np.float64)
    view = CENTER - cams[:, 4:7].mean(axis=0)  # the mean direction from the cameras to the object
    for rays in ("centroid", "box"):
        u = demo_center_axis(demo, rays=rays)
        assert abs(np.linalg.norm(u) - 1) < 1e-9
        cos = abs(u @ view) / np.linalg.norm(view)
        print(f"{rays}: axis {np.round(u, 3)}, |cos| to the viewing direction {cos:.3f}")
        assert cos > 0.9
    with pytest.raises(ValueError, match="rays"):
        demo_object_center(demo, rays="hull")
