"""The rendering grid (Fig. 5) from run folders: a recorded demo, stored views, the GT renderer."""

from __future__ import annotations

import cv2
import jax
import numpy as np

from opgen_jax.demo import save_demo, segment_object
from opgen_jax.generation import input_views, save_views, select_input_frames
from opgen_jax.geometry import Cameras, Views
from opgen_jax.report.report import GRID_AZIMUTHS_DEG, _rendering_grid, grid_viewpoints
from opgen_jax.world.demonstrator import DemoConfig, record_demo
from opgen_jax.world.render import build_scene, render
from opgen_jax.world.tasks import get_task


def test_rendering_grid_from_runs(tmp_path):
    task = get_task("mug", seed=0)
    S = 32
    demo = record_demo(jax.random.key(0), task, DemoConfig(image_size=S, motion_seconds=1.0, fps=10.0), device="cpu")
    targets = grid_viewpoints(demo)
    assert len(targets.poses) == len(GRID_AZIMUTHS_DEG)
    # an "oracle generator": GT renders at the grid's own viewpoints, stored shuffled, plus far-off
    # decoys (the demo frames), so the nearest-view lookup must find each one
    out = render(build_scene(task.mesh, device="cpu"), targets)
    perm = np.array([3, 0, 4, 1, 2])
    demo_views = input_views(demo, select_input_frames(demo, 5))
    oracle = Views(images=np.asarray(out.rgb)[perm], masks=np.asarray(out.mask)[perm],
                   cameras=Cameras(poses=np.asarray(targets.poses)[perm], intrinsics=targets.intrinsics), depth=None)
    runs = []
    for name, gen, views in (("b", "partial", demo_views), ("a", "oracle", oracle), ("c", "hull", demo_views)):
        d = tmp_path / name
        save_demo(demo, d / "demo" / "demo.zarr")
        (d / "config.yaml").write_text("task:\n  name: mug\nseed: 0\ndevice: cpu\n")
        save_views(views, d / "generation" / "views.npz")
        runs.append({"path": d, "name": name, "results": {"task": "mug", "method": "x", "generator": gen}})
    p = _rendering_grid("mug", runs, tmp_path / "grid.png")
    img = cv2.cvtColor(cv2.imread(str(p)), cv2.COLOR_BGR2RGB)
    scale, pad, head, label_w = 2, 2, 22, 90  # rendering_grid's layout
    V, R = len(GRID_AZIMUTHS_DEG), 4  # rows: GT, OP-Gen (hull), SPARTN (partial), then oracle
    assert img.shape == (head + R * (S * scale + pad) + pad, label_w + V * (S * scale + pad) + pad, 3)

    def tile(r, c):
        y, x = head + pad + r * (S * scale + pad), label_w + pad + c * (S * scale + pad)
        return img[y:y + S * scale - 12, x:x + S * scale]  # above the label strip of row 0

    gt = np.repeat(np.repeat(segment_object(np.asarray(out.rgb), np.asarray(out.mask)), scale, 1), scale, 2)
    for c in range(V):
        np.testing.assert_array_equal(tile(3, c), tile(0, c))  # oracle row == GT row, column by column
        np.testing.assert_array_equal(tile(0, c), gt[c][: S * scale - 12])
    assert tile(0, 0).std() > 5  # the object is there
    assert np.abs(tile(0, 0).astype(int) - tile(0, 3)).mean() > 1  # and seen from different sides
