"""`hull` revolve symmetry and relighting on an analytic, off-centre, one-side-seen cylinder."""

import numpy as np
import pytest
import trimesh

from opgen_jax.generation import HullConfig
from opgen_jax.generation.hull import carve, fit_axis, hull_model, render_hull
from opgen_jax.generation.metrics import psnr
from opgen_jax.generation.spiral import cameras_on_sphere
from opgen_jax.geometry import Cameras, Intrinsics
from opgen_jax.mesh import chamfer_distance
from opgen_jax.world.render import build_scene, render

INTR = Intrinsics.from_fov(60, 48, 48)
AXIS = np.array([0.012, -0.007])  # the true axis, off the centre the generator is told
CENTER = np.array([0.0, 0.0, 0.045])

# These tests pin the documented RGB-D variant (`use_depth`, with its earlier margin and
# dilation); the RGB-only default is checked where the policy decides, in test_geometry_metrics.
RGBD = dict(use_depth=True, mask_margin_px=-0.4, keep_observed_dilate=1)


@pytest.fixture(scope="module")
def cylinder_inputs():
    cyl = trimesh.creation.cylinder(radius=0.04, height=0.09, sections=64)
    cyl.apply_translation([AXIS[0], AXIS[1], 0.045])
    cyl = cyl.subdivide_to_size(0.01)
    cyl.visual = trimesh.visual.ColorVisuals(cyl, vertex_colors=np.tile([200, 120, 60, 255], (len(cyl.vertices), 1)))
    az = np.deg2rad(np.linspace(-110, -70, 5))
    el = np.deg2rad(np.linspace(25, 45, 5))
    cams = [cameras_on_sphere(CENTER, r, a[None], e[None], INTR) for r, a, e in zip(np.linspace(0.32, 0.2, 5), az, el, strict=True)]
    cams = Cameras(poses=np.concatenate([np.asarray(c.poses) for c in cams]), intrinsics=INTR)
    return cyl, render(build_scene(cyl, device="cpu"), cams).to_views(cams)


def test_fitted_axis_is_the_cylinders(cylinder_inputs):
    _, views = cylinder_inputs
    cfg = HullConfig(resolution=48)
    occ, origin, voxel = carve(views, CENTER, cfg)
    axis = fit_axis(occ, origin, voxel, CENTER, cfg)
    assert np.linalg.norm(axis - AXIS) < voxel, (axis, AXIS, voxel)


def test_revolve_contains_the_surface_and_beats_the_mirror(cylinder_inputs):
    cyl, views = cylinder_inputs
    pts, _ = trimesh.sample.sample_surface(cyl, 4000, seed=0)
    rev = hull_model(views, HullConfig(resolution=48, **{**RGBD, "mask_margin_px": 0.0}), center=CENTER, device="cpu")
    assert rev.mesh.is_watertight and rev.axis is not None
    assert rev.contains(pts).mean() >= 0.95
    cd_rev = chamfer_distance(rev.mesh, cyl)
    cd_mir = chamfer_distance(hull_model(views, HullConfig(resolution=48, symmetry="mirror_view", **RGBD), center=CENTER,
                                device="cpu").mesh, cyl)
    print(f"cylinder chamfer: revolve {cd_rev * 1000:.1f} mm, mirror {cd_mir * 1000:.1f} mm")
    assert cd_rev < 0.8 * cd_mir and cd_rev < 1.3 * rev.voxel  # conservative carve: about a voxel


def test_relit_back_matches_the_true_shading_better(cylinder_inputs):
    """Opposite the inputs, the side faces away from the light: a relit hull darkens it as the GT
    renderer does; baked colours keep the lit front's brightness."""
    cyl, _ = cylinder_inputs
    _, views = cylinder_inputs
    back = cameras_on_sphere(CENTER, 0.25, np.deg2rad(np.array([80.0, 90.0, 100.0])), np.deg2rad(np.full(3, 20.0)), INTR)
    gt = render(build_scene(cyl, table=False, device="cpu"), back)
    scores = {}
    for relight in (True, False):
        m = hull_model(views, HullConfig(resolution=48, relight=relight, **RGBD), center=CENTER, device="cpu")
        out = render_hull(m, back, device="cpu")
        both = out.masks & gt.mask
        assert both.sum() > 0.8 * gt.mask.sum()
        scores[relight] = psnr(np.where(both[..., None], out.images, 0), np.where(both[..., None], gt.rgb, 0)).mean()
    print("back-side PSNR relit / baked:", scores)
    assert scores[True] > scores[False] + 1.0
