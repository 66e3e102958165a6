"""`eschernet` through its twin (tests/generation/twins/eschernet): with EscherNet's conventions kept,
the views are the true object's and a field fitted to them is as good as the oracle's; each
convention broken on purpose (inverse, axis flip, scale, centre, field of view, plain resize) is
caught."""

from pathlib import Path

import cv2
import jax
import numpy as np
import pytest

from opgen_jax.errors import ConfigError, GeneratorError
from opgen_jax.generation import GenerationConfig, get_generator, input_views, select_input_frames
from opgen_jax.generation.config import EscherNetConfig
from opgen_jax.generation.eschernet import (
    BLENDER_FROM_OPENCV,
    DATA_TYPES,
    FAULTS,
    choose_data_type,
    eschernet_intrinsics,
    plan,
    run_eschernet,
    write_data,
)
from opgen_jax.generation.metrics import psnr
from opgen_jax.generation.protocol import composite
from opgen_jax.generation.spiral import ring_scan, spiral_queries
from opgen_jax.geometry import Intrinsics
from opgen_jax.world.render import build_scene, render
from tests.generation.scene import mug_demo, mug_task

TWIN = Path(__file__).parent / "twins" / "eschernet"
# The twin's views against GT renders at the returned cameras (64 px): what a correct adapter reaches,
# and what every broken convention stays below (measured: correct 0.968 mean IoU, 26.6 dB; the
# faults 0.0-0.59 IoU, 7-15 dB).
IOU_OK, PSNR_OK = 0.94, 24.0
IOU_BROKEN = 0.7
# A field fitted to the twin's views against one fitted to the oracle's, same scan (dB).
FIELD_TOL_DB = 1.5


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    task = mug_task()
    demo = mug_demo(image_size=48, motion_seconds=2.0)
    inputs = input_views(demo, select_input_frames(demo, 5))
    center = np.asarray(task.mesh.bounds, np.float64).mean(0)  # the bounding-box centre, EscherNet's origin
    queries = spiral_queries(center, 0.3, 24, turns=2, intrinsics=demo.intrinsics)
    mesh_file = tmp_path_factory.mktemp("twin") / "mug.ply"
    task.mesh.export(mesh_file)
    cfg = EscherNetConfig(repo=str(TWIN), checkpoint=str(mesh_file), resolution=64)
    scene = build_scene(task.mesh, table=False, device="cpu")
    return {"task": task, "inputs": inputs, "queries": queries, "cfg": cfg, "scene": scene, "center": center}


def _agreement(views, scene):
    gt = render(scene, views.cameras)
    m, g = np.asarray(views.masks), gt.mask
    iou = float(np.mean((m & g).sum((1, 2)) / np.maximum((m | g).sum((1, 2)), 1)))
    return iou, float(np.mean(psnr(composite(views.images, m), composite(gt.rgb, g))))


@pytest.fixture(scope="module")
def correct(setup):
    return run_eschernet(setup["cfg"], setup["inputs"], setup["queries"], jax.random.key(0))


def test_twin_views_are_the_true_object(setup, correct):
    assert correct.images.shape == (24, 64, 64, 3) and correct.masks.any()
    intr = correct.cameras.intrinsics
    assert (intr.fx, intr.cx, intr.width) == pytest.approx((70.0, 32.0, 64))  # 280 at 256 px
    iou, p = _agreement(correct, setup["scene"])
    print(f"eschernet twin, correct conventions: IoU {iou:.3f}, PSNR {p:.2f} dB")
    assert iou >= IOU_OK and p >= PSNR_OK


@pytest.mark.parametrize("fault", FAULTS)
def test_each_broken_convention_is_caught(setup, fault):
    try:
        views = run_eschernet(setup["cfg"], setup["inputs"], setup["queries"], jax.random.key(0), fault=fault)
    except GeneratorError as e:  # the twin refused poses far from EscherNet's training radius
        assert "training radius" in str(e)
        return
    iou, p = _agreement(views, setup["scene"])
    print(f"eschernet twin, fault {fault}: IoU {iou:.3f}, PSNR {p:.2f} dB")
    assert iou < IOU_BROKEN and p < PSNR_OK


@pytest.mark.slow  # two field fits: ~2 min on an idle 2-core CPU (measured 27.7 dB vs the oracle's 26.2 dB)
def test_field_from_twin_views_reaches_the_oracle(setup, correct):
    from opgen_jax.generation.stage import fit_nerf, render_nerf
    from opgen_jax.nerf import NerfConfig

    c = setup["center"]
    gcfg = GenerationConfig()
    oracle = get_generator("oracle", gcfg, task=setup["task"], device="cpu").generate(
        setup["inputs"], setup["queries"], jax.random.key(0))
    scan = ring_scan(c, 0.3, n_rings=2, per_ring=8, elevation_deg=(20.0, 50.0), intrinsics=Intrinsics.from_fov(60, 48, 48))
    gt = render(setup["scene"], scan)
    nerf_cfg = NerfConfig.smoke(n_steps=300, center=tuple(c), half_size=0.1)
    scores = {}
    for name, views in (("oracle", oracle), ("eschernet", correct)):
        pred = render_nerf(fit_nerf(views, nerf_cfg, jax.random.key(1), c), scan)
        scores[name] = float(np.mean(psnr(composite(pred.images, pred.masks), composite(gt.rgb, gt.mask))))
    print("field PSNR on the GT scan:", {k: round(v, 2) for k, v in scores.items()})
    assert scores["eschernet"] >= scores["oracle"] - FIELD_TOL_DB


def test_written_layout_follows_eschernet(setup, tmp_path):
    cfg, inputs, queries = setup["cfg"], setup["inputs"], setup["queries"]
    p = plan(cfg, inputs, queries)
    names = write_data(tmp_path, cfg, inputs, p, "GSO3D")
    assert names == ["opgen_000"]
    obj = tmp_path / names[0]
    n_in = len(p["keep"])
    for j in range(n_in):
        RT = np.load(obj / "render_mvs_25" / "model" / f"{j:03d}.npy")
        assert RT.shape == (3, 4)
        R, t = RT[:, :3], RT[:, 3]
        eye = -R.T @ t
        # Blender axes: the camera looks down its -z at the origin (the object), +x horizontal
        np.testing.assert_allclose(-R[2], -eye / np.linalg.norm(eye), atol=1e-9)
        assert abs(R[0, 2]) < 1e-9
        lo, hi = cfg.radius_range
        assert 0.5 * lo < np.linalg.norm(eye) < 1.5 * hi
        img = cv2.imread(str(obj / "render_mvs_25" / "model" / f"{j:03d}.png"), cv2.IMREAD_UNCHANGED)
        assert img.shape == (64, 64, 4)
        assert np.all(img[img[..., 3] == 0][:, :3] == 255)  # white wherever it is transparent
    targets = sorted((obj / "render_sync_36_single" / "model").glob("*.npy"))
    assert len(targets) == DATA_TYPES["GSO3D"][0] == 36
    RT = np.load(targets[0])
    eye = -RT[:, :3].T @ RT[:, 3]
    np.testing.assert_allclose(RT[2, :3], -eye / np.linalg.norm(eye), atol=1e-9)  # OpenCV: +z at the object
    np.testing.assert_allclose(np.load(targets[-1]), np.load(obj / "render_sync_36_single" / "model" / "023.npy"))
    # the placed queries are where the file says, in metres: undo the scale and the centre
    c2w = np.linalg.inv(np.concatenate([RT, [[0, 0, 0, 1]]]))
    np.testing.assert_allclose(c2w[:3, 3] / p["scale"] + p["center"], p["queries_c2w"][0, :3, 3], atol=1e-9)
    assert np.allclose(BLENDER_FROM_OPENCV @ BLENDER_FROM_OPENCV, np.eye(4))


def test_queries_move_out_until_the_object_fits(setup):
    cfg, inputs, c = setup["cfg"], setup["inputs"], setup["center"]
    near = spiral_queries(c, 0.08, 6, intrinsics=inputs.cameras.intrinsics)
    p = plan(cfg, inputs, near)
    d = np.linalg.norm(p["queries_c2w"][:, :3, 3] - c, axis=1)
    half = np.arctan(0.5 * 64 / eschernet_intrinsics(cfg, 64).fx)
    np.testing.assert_allclose(d, p["object_radius"] / np.sin(cfg.fov_margin * half))
    assert p["object_radius"] == pytest.approx(0.072, abs=0.012)  # the mug's bounding sphere is 0.080 m


def test_data_type_and_errors(setup, tmp_path):
    cfg = EscherNetConfig()
    assert choose_data_type(cfg, 24) == "GSO3D" and choose_data_type(cfg, 100) == "GSO100"
    assert choose_data_type(cfg, 72) == "GSO3D" and choose_data_type(cfg, 101) == "GSO3D"
    inp, q = setup["inputs"], setup["queries"]
    with pytest.raises(ConfigError, match="generator.eschernet.repo"):
        run_eschernet(cfg, inp, q)
    with pytest.raises(ConfigError, match="not an EscherNet checkout"):
        run_eschernet(EscherNetConfig(repo=str(tmp_path)), inp, q)
    with pytest.raises(ConfigError, match="data_type"):
        EscherNetConfig(data_type="NeRF").validate()
    (tmp_path / "6DoF").mkdir()
    (tmp_path / "eval_eschernet.py").write_text("import diffusers_of_eschernet_env\n")
    with pytest.raises(GeneratorError, match="(?s)No module named.*generator.eschernet.python"):
        run_eschernet(EscherNetConfig(repo=str(tmp_path)), inp, q)
    with pytest.raises(GeneratorError, match="not found"):
        run_eschernet(EscherNetConfig(repo=str(tmp_path), python="/nonexistent/python"), inp, q)


def test_registered_with_its_config(setup):
    g = get_generator("eschernet", GenerationConfig(eschernet=setup["cfg"]))
    assert g.name == "eschernet" and not g.any_pose
