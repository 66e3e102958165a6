"""The depth signal against the appearance gap, on straight approaches rendered by the real GT renderer."""

from __future__ import annotations

import jax.numpy as jnp
import jaxlie
import numpy as np
import pytest

from opgen_jax.errors import OpgenError
from opgen_jax.geometry import Cameras, Intrinsics
from opgen_jax.renderers import gt_segmented_renderer
from opgen_jax.report.depth_signal import _pick, main, signal_rows
from opgen_jax.world.task import default_T_eef_cam
from opgen_jax.world.tasks import get_task

STEP = 0.003  # the paper preset's spacing near the goal


@pytest.fixture(scope="module")
def approaches():
    """Four straight approaches to the mug's bottleneck (fixed orientation), 3 mm apart, 15 cm long:
    (distances, episode_ends, cam_poses, render_true)."""
    task = get_task("mug")
    bn = np.asarray(task.bottleneck, np.float64)
    c = np.asarray(task.object_center, np.float64)
    u0 = (bn[4:] - c) / np.linalg.norm(bn[4:] - c)
    rng = np.random.default_rng(0)
    eef, ends, d = [], [], []
    for _ in range(4):
        u = u0 + 0.3 * rng.normal(size=3)
        u /= np.linalg.norm(u)
        steps = np.arange(0.15, -1e-9, -STEP)
        for s in steps:
            q = bn.copy()
            q[4:] = bn[4:] + u * s
            eef.append(q)
        d.extend(steps)
        ends.append(len(eef))
    T = jaxlie.SE3(jnp.asarray(np.asarray(default_T_eef_cam(), np.float32)))
    cams = np.asarray((jaxlie.SE3(jnp.asarray(np.asarray(eef, np.float32))) @ T).wxyz_xyz)
    intr = Intrinsics.from_fov(70.0, 64, 64)
    gt = gt_segmented_renderer(task.mesh, "cpu")

    def render_true(poses):
        return np.asarray(gt(Cameras(poses=jnp.asarray(poses), intrinsics=intr)))

    return np.asarray(d), np.asarray(ends), cams, render_true


def test_training_views_equal_to_the_truth_have_no_gap(approaches, tmp_path):
    import cv2

    d, ends, cams, render = approaches
    res = signal_rows(d, ends, render(cams), cams, render, grid=tmp_path / "g.png")
    g = cv2.imread(str(tmp_path / "g.png"))
    assert g.shape == (2 * 64 * 3, 4 * 64 * 3, 3)
    np.testing.assert_array_equal(g[: 64 * 3], g[64 * 3:])  # training views = true views
    assert res["gap_near"] == 0.0 and all(r["gap"] == 0.0 for r in res["rows"])
    assert res["n_reference"] == 4 and [r["n"] for r in res["rows"]] == [4] * len(res["rows"])
    sig = {r["d_cm"]: r["signal"] for r in res["rows"]}
    # moving out changes the true view more the farther it goes; no gap: any signal beats it
    assert 0.0 < sig[1.2] < sig[3.0] < sig[8.0]
    assert res["gap_equivalent_cm"] == 1.2
    for r in res["rows"]:
        assert abs(r["d_median_cm"] - r["d_cm"]) <= 0.15 + 1e-9


def test_a_constant_brightness_error_is_measured_as_the_gap(approaches):
    d, ends, cams, render = approaches
    true = render(cams)
    brighter = np.clip(true.astype(np.int16) + 10, 0, 255).astype(np.uint8)
    saturated = float(np.mean(true > 245))
    res = signal_rows(d, ends, brighter, cams, render)
    assert 10 * (1 - saturated) - 0.5 <= res["gap_near"] <= 10.0
    # the gap-equivalent distance is the first distance whose signal exceeds the near gap
    # the signal is the true views' own: the same as without the error
    same = signal_rows(d, ends, true, cams, render)
    assert [r["signal"] for r in res["rows"]] == [r["signal"] for r in same["rows"]]
    eq = res["gap_equivalent_cm"]
    before = [r for r in res["rows"] if eq is None or r["d_cm"] < eq]
    assert all(r["signal"] <= res["gap_near"] for r in before)
    assert eq is None or next(r for r in res["rows"] if r["d_cm"] == eq)["signal"] > res["gap_near"]
    assert eq is None or eq > 1.2  # a 10/255 error hides the first step out


def test_pick_respects_the_tolerance():
    d = np.array([0.05, 0.02, 0.011, 0.006, 0.0, 0.05, 0.03, 0.0])
    ends = np.array([5, 8])
    np.testing.assert_array_equal(_pick(d, ends, 0.006, 0.0024), [3, -1])
    np.testing.assert_array_equal(_pick(d, ends, 0.03, 0.005), [-1, 6])


def test_no_pose_near_the_reference_is_one_clear_error(approaches):
    d, ends, cams, render = approaches
    with pytest.raises(OpgenError, match="no trajectory has a pose"):
        signal_rows(d + 0.05, ends, render(cams), cams, render)
    # poses 3 cm apart (too few points per trajectory): the message says where the nearest are
    keep = (d < 1e-6) | (d > 0.0299)  # each approach keeps its goal pose and those 3 cm or more out
    ep = np.searchsorted(ends, np.arange(len(d)), side="right")
    sparse_ends = np.cumsum(np.bincount(ep[keep], minlength=len(ends)))
    with pytest.raises(OpgenError, match=r"second-nearest pose is a median 3\.00 cm out.*raise augment\.num_points"):
        signal_rows(d[keep], sparse_ends, render(cams[keep]), cams[keep], render)


def test_cli_names_a_missing_dataset(tmp_path, capsys):
    assert main([str(tmp_path)]) == 2
    assert "dataset/dataset.zarr is missing" in capsys.readouterr().err


def test_render_overrides_replace_nested_fields_and_name_unknown_keys():
    from opgen_jax.compose import compose_config
    from opgen_jax.report.depth_signal import _with_overrides

    cfg = compose_config(["task=mug", "preset=smoke"])
    new = _with_overrides(cfg, ["generator.hull.view_texture=true", "augment.renderer=generator"])
    assert new.generator.hull.view_texture is True and new.augment.renderer == "generator"
    assert cfg.generator.hull.view_texture is False  # the run's own config is left alone
    assert new.generator.hull.resolution == cfg.generator.hull.resolution
    with pytest.raises(OpgenError, match="unknown key 'generator.hull.nope'"):
        _with_overrides(cfg, ["generator.hull.nope=1"])
    with pytest.raises(OpgenError, match="not key=value"):
        _with_overrides(cfg, ["augment.renderer"])


def test_gap_parts_put_each_kind_of_error_where_it_arises(approaches):
    from opgen_jax.report.depth_signal import gap_parts

    d, ends, cams, render = approaches
    true = render(cams[-8:])  # near the bottleneck: the mug fills much of the view
    same = gap_parts(true, true)
    assert same["silhouette"] == same["outline"] == same["interior"] == same["silhouette_px"] == 0.0
    assert same["outline_px"] > 0 and same["interior_px"] > same["outline_px"]
    # a brightness error on the object only: no silhouette part, the rest inside and at the outline
    obj = true.max(-1, keepdims=True) > 0
    brighter = np.where(obj, np.clip(true.astype(np.int16) + 10, 0, 255), 0).astype(np.uint8)
    p = gap_parts(brighter, true)
    assert p["silhouette"] == 0.0 and p["interior"] > p["outline"] > 0.0
    whole = float(np.mean(np.abs(brighter.astype(np.float32) - true.astype(np.float32))))
    assert p["silhouette"] + p["outline"] + p["interior"] == pytest.approx(whole, rel=1e-5)
    # the object shifted by two pixels: a silhouette part of two columns at each side of every row it
    # spans (more where the handle leaves a hole)
    shifted = np.roll(true, 2, axis=2)
    q = gap_parts(shifted, true)
    rows_spanned = obj[..., 0].any(2).sum(1).mean()
    assert q["silhouette"] > 0.0 and 3.5 * rows_spanned <= q["silhouette_px"] <= 6 * rows_spanned
    whole = float(np.mean(np.abs(shifted.astype(np.float32) - true.astype(np.float32))))
    assert q["silhouette"] + q["outline"] + q["interior"] == pytest.approx(whole, rel=1e-5)
