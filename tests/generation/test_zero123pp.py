"""`zero123pp` through its twin (tests/generation/twins/zero123pp, a stand-in for its diffusers
pipeline): its fixed 3 x 2 grid read with its conventions gives the true object's views at the
returned cameras; each convention broken on purpose is caught."""

from pathlib import Path

import numpy as np
import pytest

from opgen_jax.errors import GeneratorError
from opgen_jax.generation import GenerationConfig, get_generator, input_views, select_input_frames
from opgen_jax.generation.config import Zero123ppConfig
from opgen_jax.generation.metrics import psnr
from opgen_jax.generation.object_frame import object_center
from opgen_jax.generation.protocol import cam_to_world, composite
from opgen_jax.generation.spiral import spiral_queries
from opgen_jax.generation.zero123pp import (
    FAULTS,
    choose_frames,
    condition_image,
    run_pipeline,
    views_from_grid,
)
from opgen_jax.world.render import build_scene, render
from tests.generation.scene import mug_demo, mug_task

TWIN = Path(__file__).parent / "twins" / "zero123pp"
# Against GT renders at the returned cameras (64 px). Measured: correct 0.92 IoU / 19.3 dB (the
# camera distance, read off the silhouettes, comes out ~4 % long; 0.97 IoU at the true distance);
# the faults 0.36-0.86 IoU, 5-15 dB.
IOU_OK, PSNR_OK = 0.88, 17.0
IOU_BROKEN, PSNR_BROKEN = 0.87, 16.5


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    root = Path(__file__).parents[2]
    mp.setenv("PYTHONPATH", f"{TWIN}:{root}")  # the twin's `diffusers` and `torch` for the runner
    task = mug_task()
    demo = mug_demo(image_size=48, motion_seconds=2.0)
    inputs = input_views(demo, select_input_frames(demo, 5))
    c = np.asarray(task.mesh.bounds, np.float64).mean(0)
    queries = spiral_queries(c, 0.3, 8, intrinsics=demo.intrinsics)
    mesh_file = tmp_path_factory.mktemp("twin") / "mug.ply"
    task.mesh.export(mesh_file)
    cfg = Zero123ppConfig(model=str(mesh_file), device="cpu", output_size=64)
    center = object_center(inputs, cam_to_world(np.asarray(queries.poses)))
    i = int(choose_frames(inputs, center, 1)[0])
    grid = run_pipeline(cfg, condition_image(cfg, inputs, center, i), seed=0)
    yield {"cfg": cfg, "inputs": inputs, "queries": queries, "center": center, "frame": i, "grid": grid,
           "scene": build_scene(task.mesh, table=False, device="cpu")}
    mp.undo()


def _agreement(views, scene):
    gt = render(scene, views.cameras)
    m, g = np.asarray(views.masks), gt.mask
    iou = float(np.mean((m & g).sum((1, 2)) / np.maximum((m | g).sum((1, 2)), 1)))
    return iou, float(np.mean(psnr(composite(views.images, m), composite(gt.rgb, g))))


def test_grid_read_with_its_conventions_is_the_true_object(run):
    assert run["grid"].shape == (960, 640, 3)
    v = views_from_grid(run["cfg"], run["inputs"], run["center"], run["frame"], run["grid"])
    assert v.images.shape == (6, 64, 64, 3)
    iou, p = _agreement(v, run["scene"])
    print(f"zero123pp twin, correct conventions: IoU {iou:.3f}, PSNR {p:.2f} dB")
    assert iou >= IOU_OK and p >= PSNR_OK


@pytest.mark.parametrize("fault", FAULTS)
def test_each_broken_convention_is_caught(run, fault):
    v = views_from_grid(run["cfg"], run["inputs"], run["center"], run["frame"], run["grid"], fault)
    iou, p = _agreement(v, run["scene"])
    print(f"zero123pp twin, fault {fault}: IoU {iou:.3f}, PSNR {p:.2f} dB")
    assert iou < IOU_BROKEN and p < PSNR_BROKEN


def test_registered_and_a_missing_interpreter(run):
    g = get_generator("zero123pp", GenerationConfig(zero123pp=run["cfg"]))
    assert g.name == "zero123pp" and not g.any_pose
    with pytest.raises(GeneratorError, match="not found"):
        run_pipeline(Zero123ppConfig(python="/nonexistent/python"), np.zeros((8, 8, 4), np.uint8), 0)
