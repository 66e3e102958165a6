"""Near the bottleneck: label onset and pose spacing measured on an analytic trajectory, densification,
the close radius, and the default path unchanged."""

import dataclasses
import json

import numpy as np
import pytest

from opgen_jax.augment.config import AugmentConfig
from opgen_jax.augment.dataset import load_dataset
from opgen_jax.augment.labels import action_chunks, oversampling_weights
from opgen_jax.augment.near import densify_near, near_facts
from opgen_jax.augment.stage import build_dataset
from opgen_jax.config import OpgenConfig
from opgen_jax.errors import ConfigError
from opgen_jax.geometry import Intrinsics
from opgen_jax.validate import validate_config

CENTRE = np.array([0.10, 0.20, 0.15])
DIRECTION = np.array([2.0, -1.0, 2.0]) / 3.0  # unit: the approach comes in along it
ALPHA = 10.0  # rad per m: the EEF turns about z as it approaches, so interpolated rotations are tested too
BOTTLENECK = np.concatenate([[1.0, 0.0, 0.0, 0.0], CENTRE])


def pose_at(r):
    """The analytic trajectory at distance `r` (m) from the bottleneck: on a line, rotated ALPHA * r about z."""
    r = np.asarray(r, np.float64)
    q = np.stack([np.cos(ALPHA * r / 2), 0 * r, 0 * r, np.sin(ALPHA * r / 2)], axis=-1)
    return np.concatenate([q, CENTRE + r[..., None] * DIRECTION], axis=-1)


def episodes(specs):
    """Episodes of `n` poses uniformly `s` apart ending at distance `end` (m): (poses, ends, distances)."""
    r = [end + s * np.arange(n - 1, -1, -1) for s, n, end in specs]
    return pose_at(np.concatenate(r)), np.cumsum([n for _, n, _ in specs]), r


def test_near_facts_on_an_analytic_trajectory():
    # spacings 3.5 and 4.5 mm to the bottleneck; a third episode stops 2 cm short (never labelled)
    poses, ends, _ = episodes([(0.0035, 30, 0.0), (0.0045, 25, 0.0), (0.003, 10, 0.02)])
    d = np.linalg.norm(poses[:, 4:] - CENTRE, axis=1)
    f = near_facts(poses, ends, BOTTLENECK, (d < 0.01).astype(np.float32))
    # by hand: the first pose under 1 cm is at 3 * 3.5 = 7 mm and at 2 * 4.5 = 9 mm
    assert f["label_onset_m"]["min"] == pytest.approx(0.007)
    assert f["label_onset_m"]["max"] == pytest.approx(0.009)
    assert f["label_onset_m"]["median"] == pytest.approx(0.008)
    assert (f["label_onset_m"]["episodes"], f["label_onset_m"]["never"]) == (2, 1)
    # under 3 cm: poses 0 ... 28 mm (8 steps of 3.5), 0 ... 27 mm (6 of 4.5), 20 ... 29 mm (3 of 3)
    s = f["near_spacing_mm"]
    assert s["steps"] == 8 + 6 + 3
    assert s["median"] == pytest.approx(3.5) and s["min"] == pytest.approx(3.0) and s["max"] == pytest.approx(4.5)
    assert s["radius_m"] == 0.03


def test_densify_subdivides_only_near_the_bottleneck():
    poses, ends, _ = episodes([(0.0035, 30, 0.0), (0.0045, 25, 0.0)])
    out, new_ends = densify_near(poses, ends, BOTTLENECK, radius=0.02, step=0.001)
    # by hand: steps with an end under 2 cm are the 6 ending at 17.5 mm or nearer (3 poses added in
    # each, 0.875 mm apart) and the 5 ending at 18 mm or nearer (4 added, 0.9 mm apart)
    assert new_ends.tolist() == [30 + 18, 48 + 25 + 20]
    d = np.linalg.norm(out[:, 4:] - CENTRE, axis=1)
    np.testing.assert_allclose(out, pose_at(d), atol=1e-12)  # every pose on the analytic trajectory
    # the given poses are kept verbatim and in order
    at, j = [], 0
    for p in poses:  # each given pose, searched for after the previous one's place
        j += int(np.argmax(np.all(out[j:] == p, axis=1)))
        assert np.array_equal(out[j], p)
        at.append(j)
        j += 1
    assert at[29] == new_ends[0] - 1 and at[-1] == new_ends[1] - 1  # the episodes end where they did
    steps = np.linalg.norm(np.diff(out[:, 4:], axis=0), axis=1)
    same = np.ones(len(steps), bool)
    same[new_ends[:-1] - 1] = False
    assert steps[same & (np.minimum(d[:-1], d[1:]) < 0.02)].max() <= 0.001 + 1e-12
    # farther out the 29 - 6 and 24 - 5 steps of 3.5 and 4.5 mm are as they were
    long = same & (steps > 0.001 + 1e-12)
    np.testing.assert_allclose(np.sort(steps[long]), [0.0035] * 23 + [0.0045] * 19, atol=1e-12)
    o0, e0 = densify_near(poses, ends, BOTTLENECK, radius=0.0, step=0.001)
    assert o0 is not None and np.array_equal(o0, poses) and np.array_equal(e0, ends)


def _build(tmp_path, name, poses, ends, cfg):
    imgs = np.random.default_rng(0).integers(0, 255, (len(poses), 8, 8, 3), dtype=np.uint8)
    calls = []

    def render_fn(cams):  # counts what it is asked to render
        calls.append(len(cams))
        return np.zeros((len(cams), 8, 8, 3), np.uint8)

    kw = dict(bottleneck=BOTTLENECK, T_eef_cam=np.array([1.0, 0, 0, 0, 0, 0, 0.05]),
              intrinsics=Intrinsics.from_fov(70.0, 8, 8), cfg=cfg, progress=False)
    if cfg.densify_radius > 0:
        s = build_dataset(tmp_path / name, poses, ends, render_fn=render_fn, **kw)
    else:
        s = build_dataset(tmp_path / name, poses, ends, render_fn=None, images=imgs, **kw)
    return s, load_dataset(tmp_path / name), sum(calls)


def test_default_labels_are_the_papers_rule_unchanged(tmp_path):
    """The default path against the labelling as it was before the options (a frozen copy)."""
    poses, ends, _ = episodes([(0.0035, 30, 0.0), (0.0045, 25, 0.0)])
    s, ds, _ = _build(tmp_path, "a.zarr", poses, ends, AugmentConfig())
    d = np.linalg.norm(poses[:, 4:] - CENTRE, axis=1)
    g = (d < 0.01).astype(np.float32)  # "within 1 cm of the bottleneck"
    np.testing.assert_array_equal(ds.gripper, g)
    np.testing.assert_array_equal(ds.action, action_chunks(poses, ends, g, 4))
    np.testing.assert_array_equal(ds.weight, oversampling_weights(g > 0.5, 0.1))
    np.testing.assert_array_equal(ds.eef_pose, poses.astype(np.float32))
    assert set(ds.attrs) == {"num_points", "horizon", "gripper_radius", "oversample_fraction", "intrinsics",
                             "T_eef_cam", "bottleneck", "action_stats"}
    assert s["num_points"] == len(poses) and "densified" not in s
    assert s["label_onset_m"]["median"] == pytest.approx(0.008)
    json.dumps(s)  # summary.json material
    # the options at their defaults, spelt out, write the same store byte for byte
    _build(tmp_path, "b.zarr", poses, ends, AugmentConfig(close_radius=None, densify_radius=0.0, densify_step=0.002))
    files = sorted(p.relative_to(tmp_path / "a.zarr") for p in (tmp_path / "a.zarr").rglob("*") if p.is_file())
    assert files and all((tmp_path / "a.zarr" / f).read_bytes() == (tmp_path / "b.zarr" / f).read_bytes() for f in files)


def test_close_radius_and_densify_in_the_dataset(tmp_path):
    poses, ends, _ = episodes([(0.0035, 30, 0.0), (0.0045, 25, 0.0)])
    cfg = AugmentConfig(close_radius=0.006, densify_radius=0.02, densify_step=0.001, oversample_fraction=0.3)
    s, ds, rendered = _build(tmp_path, "c.zarr", poses, ends, cfg)
    assert s["densified"] == 38 and s["num_points"] == len(ds.img) == 93 == rendered
    d = np.linalg.norm(ds.eef_pose[:, 4:].astype(np.float64) - CENTRE, axis=1)
    np.testing.assert_array_equal(ds.gripper, (d < 0.006).astype(np.float32))
    # the oversampled poses are still those within gripper_radius (1 cm), given 30 % of the mass
    near = d < 0.01
    assert (ds.weight * near).sum() / ds.weight.sum() == pytest.approx(0.3, rel=1e-5)
    assert s["near_fraction"] == pytest.approx(near.mean())
    # by hand: the first pose under 6 mm: 7 - 0.875 * 2 = 5.25 mm and 9 - 0.9 * 4 = 5.4 mm
    assert s["label_onset_m"]["min"] == pytest.approx(0.00525, abs=1e-7)
    assert s["label_onset_m"]["max"] == pytest.approx(0.0054, abs=1e-7)
    assert s["near_spacing_mm"]["max"] == pytest.approx(4.5, abs=1e-4)  # 2 to 3 cm: not densified
    assert ds.attrs["close_radius"] == 0.006 and ds.attrs["densify_radius"] == 0.02
    # densification needs a renderer: with the demo's own frames it is skipped, and says so
    s3 = build_dataset(tmp_path / "e.zarr", poses, ends, bottleneck=BOTTLENECK, T_eef_cam=np.array([1.0, 0, 0, 0, 0, 0, 0]),
                       intrinsics=Intrinsics.from_fov(70.0, 8, 8), render_fn=None, progress=False, cfg=cfg,
                       images=np.zeros((len(poses), 8, 8, 3), np.uint8))
    assert s3["num_points"] == len(poses) and s3["densified"].startswith("not applied")


@pytest.mark.parametrize("field, value, needle", [("close_radius", 0.0, "augment.close_radius=0.0"),
                                                   ("densify_radius", -0.01, "augment.densify_radius=-0.01"),
                                                   ("densify_step", 0.0, "augment.densify_step=0.0")])
def test_options_are_range_checked(field, value, needle):
    cfg = OpgenConfig(device="cpu")
    validate_config(dataclasses.replace(cfg, augment=AugmentConfig(close_radius=0.005, densify_radius=0.02)), "augment")
    with pytest.raises(ConfigError, match=needle):
        validate_config(dataclasses.replace(cfg, augment=dataclasses.replace(AugmentConfig(), **{field: value})), "augment")


def test_default_options_keep_the_dataset_stage_key(tmp_path):
    """A run folder made before the options keeps its dataset key (so `opgen run` does not redo it)."""
    from opgen_jax.cli import compose_config
    from opgen_jax.pipeline import Pipeline, RunDir
    from opgen_jax.rundir import config_key

    def keys(*over):
        # the options off (the project's defaults turn close_radius and the approach cone on)
        cfg = compose_config(["preset=smoke", "device=cpu", "augment.close_radius=null", "atg.approach_cone_deg=0", *over])
        return cfg, Pipeline(cfg, RunDir(tmp_path / str(len(list(tmp_path.iterdir())))), log=lambda _: None)

    cfg, p = keys()
    before = ("num_points", "horizon", "gripper_radius", "oversample_fraction", "render_batch", "renderer")
    assert p.keys["dataset"] == config_key(p.keys["atg"], {k: getattr(cfg.augment, k) for k in before}, p.spec)
    assert keys("augment.densify_step=0.005")[1].keys["dataset"] == p.keys["dataset"]  # no effect while off
    on = {keys(o)[1].keys["dataset"] for o in ("augment.close_radius=0.006", "augment.densify_radius=0.03")}
    assert len(on) == 2 and p.keys["dataset"] not in on
    assert keys("augment.close_radius=0.006")[1].keys["atg"] == p.keys["atg"]  # the trajectories are reused


def test_the_projects_defaults_are_the_measured_label_fix():
    """The project's config turns on the 0.7 cm close label and the 30-degree approach cone
    (docs/stops.md, "The label ceiling"); the library's dataclasses keep the paper-literal rule."""
    from opgen_jax.atg import ATGConfig
    from opgen_jax.cli import compose_config

    for preset in ("smoke", "cpu", "paper"):
        cfg = compose_config([f"preset={preset}", "device=cpu"])
        assert cfg.augment.close_radius == 0.007 and cfg.atg.approach_cone_deg == 30.0, preset
        assert cfg.atg.approach_rot_deg == 0.0
    assert AugmentConfig().close_radius is None and ATGConfig().approach_cone_deg == 0.0
    old = compose_config(["preset=smoke", "device=cpu", "augment.close_radius=null", "atg.approach_cone_deg=0"])
    assert old.augment.close_radius is None and old.atg.approach_cone_deg == 0.0
