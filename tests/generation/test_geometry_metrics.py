"""Silhouette metrics (area ratio, IoU) on constructed masks, the near-bottleneck probes, and the
hull's silhouettes where the policy decides (RGB only) against the ground-truth renderer."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from opgen_jax.generation import GenerationConfig, HullConfig
from opgen_jax.generation.hull import hull_model, render_hull
from opgen_jax.generation.metrics import (
    NEAR_DISTANCES_M,
    near_bottleneck_poses,
    silhouette,
    silhouette_summary,
)
from opgen_jax.generation.oracle import gt_renderer
from opgen_jax.generation.stage import generation_inputs, metrics_scan, silhouette_metrics


def _disc(r, size=64, c=(32, 32)):
    y, x = np.mgrid[:size, :size]
    return (x - c[0] + 0.5) ** 2 + (y - c[1] + 0.5) ** 2 < r**2


def test_silhouette_closed_form():
    small, big = _disc(10), _disc(20)
    s = silhouette(small[None], big[None])
    assert s["iou"][0] == pytest.approx(small.sum() / big.sum())  # nested: intersection = the small one
    assert s["area_ratio"][0] == pytest.approx(small.sum() / big.sum())
    assert silhouette(big[None], big[None])["iou"][0] == 1.0
    apart = silhouette(_disc(5, c=(10, 10))[None], _disc(5, c=(50, 50))[None])
    assert apart["iou"][0] == 0.0 and apart["area_ratio"][0] == pytest.approx(1.0)
    empty = silhouette(np.zeros((1, 8, 8), bool), np.zeros((1, 8, 8), bool))
    assert np.isnan(empty["iou"][0]) and np.isnan(empty["area_ratio"][0])


def test_summary_weighs_by_pixels_and_groups():
    pred = np.stack([_disc(10), _disc(20)])
    gt = np.stack([_disc(20), _disc(20)])
    out = silhouette_summary(pred, gt, np.array([0, 1]), [0.0, 1.0], "distance_m")
    assert out["area_ratio"] == pytest.approx((pred[0].sum() + pred[1].sum()) / (2 * gt[0].sum()))
    assert out["area_ratio_by_distance_m"][1] == pytest.approx(1.0)
    assert out["iou_by_distance_m"][0] == pytest.approx(pred[0].sum() / gt[0].sum())


def test_near_bottleneck_probes_lie_on_the_approach():
    b = np.concatenate([Rotation.from_euler("xyz", [0.3, -0.5, 1.0]).as_quat(scalar_first=True), [0.1, -0.2, 0.3]])
    poses, which = near_bottleneck_poses(b, lateral_m=0.005)
    assert len(poses) == 5 * len(NEAR_DISTANCES_M)
    approach = Rotation.from_quat(b[:4], scalar_first=True).as_matrix()[:, 2]
    np.testing.assert_allclose(poses[:, :4], np.tile(b[:4], (len(poses), 1)))
    rel = poses[:, 4:7] - b[4:7]
    along = -rel @ approach
    np.testing.assert_allclose(along, np.asarray(NEAR_DISTANCES_M)[which], atol=1e-12)
    side = np.linalg.norm(rel + along[:, None] * approach, axis=1)
    assert set(np.round(side, 6)) == {0.0, 0.005}


@pytest.fixture(scope="module")
def mug_setup():
    """The built-in mug task, a short demo at the paper's 64 px, the hull's inputs and a GT scan."""
    import jax

    from opgen_jax.world.demonstrator import DemoConfig, record_demo
    from opgen_jax.world.tasks import get_task

    task = get_task("mug", seed=0)
    demo = record_demo(jax.random.PRNGKey(0), task, DemoConfig(motion_seconds=2.0, fps=10.0), device="cpu")
    cfg = GenerationConfig(generator="hull", hull=HullConfig(resolution=48))
    _, inputs, _, _, radius = generation_inputs(demo, cfg)
    centre = np.asarray(task.object_center)
    scan = metrics_scan(centre, radius, GenerationConfig(metric_rings=1, metric_per_ring=8), demo.intrinsics)
    render_gt = gt_renderer(task.mesh, device="cpu")
    return demo, inputs, scan, centre, lambda cams: np.asarray(render_gt(cams).masks)


def _hull_silhouettes(mug_setup, hull_cfg):
    demo, inputs, scan, centre, gt = mug_setup
    model = hull_model(inputs, hull_cfg, device="cpu")
    return silhouette_metrics(lambda c: np.asarray(render_hull(model, c, device="cpu").masks), gt, demo, scan, centre)


def test_rgb_hull_matches_the_true_size_near_the_bottleneck(mug_setup):
    m = _hull_silhouettes(mug_setup, HullConfig(resolution=48))
    near, far = m["near"], m["far"]
    print(f"mug hull: near area ratio {near['area_ratio']:.3f} IoU {near['iou']:.3f}, far IoU {far['iou']:.3f}")
    assert abs(near["area_ratio"] - 1.0) < 0.05 and near["iou"] > 0.8
    assert len(far["iou_by_azimuth_deg"]) == 8 and far["iou"] > 0.5
    assert "evaluation only" in m["note"]


def test_a_shrunk_hull_fails_the_size_check(mug_setup):
    """The measurement can fail: a carve 0.8 px tighter looks too small (too far) near the bottleneck."""
    near = _hull_silhouettes(mug_setup, HullConfig(resolution=48, mask_margin_px=-1.6))["near"]
    assert near["area_ratio"] < 0.94
