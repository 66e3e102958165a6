"""The SSIM-vs-success scatter (Fig. 6): its points from run folders and a valid PNG."""

from __future__ import annotations

import cv2
import numpy as np

from opgen_jax.report.report import scan_runs, write_table_report
from opgen_jax.report.scatter import plot_ssim_vs_success, ssim_success_points
from tests.report._runs import make_run

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_points_and_png(tmp_path):
    root = tmp_path / "runs"
    make_run(root, "a", task="mug", method="op_gen", generator="hull", narrow=(3, 10), omni=(1, 4),
             metrics={"ssim_object": 0.91, "ssim_object_opposite": 0.83, "ssim": 0.5})
    make_run(root, "b", task="mug", method="ub", generator="scan", narrow=(9, 10),
             metrics={"ssim": 0.97, "ssim_opposite": 0.96})  # no object SSIM: full-image SSIM
    make_run(root, "c", task="mug", method="spartn", generator="partial", narrow=(1, 10),
             metrics={"psnr": 20.0})  # no SSIM at all: no point
    make_run(root, "d", task="mug", method="no_aug", narrow=(0, 10))  # no metrics: no point
    runs, _ = scan_runs(root)
    pts = {p["label"]: p for p in ssim_success_points(runs)}
    assert set(pts) == {"op_gen [hull]", "ub [scan]"}
    assert pts["op_gen [hull]"] == {"label": "op_gen [hull]", "task": "mug", "ssim": 0.91, "ssim_opposite": 0.83,
                                    "narrow": 0.3, "omni": 0.25}
    assert pts["ub [scan]"]["ssim"] == 0.97 and pts["ub [scan]"]["ssim_opposite"] == 0.96
    assert pts["ub [scan]"]["omni"] is None

    md = write_table_report(root, videos=0).read_text()
    png = root / "report" / "ssim_vs_success.png"
    assert "](report/ssim_vs_success.png)" in md
    assert png.read_bytes()[:8] == PNG_MAGIC
    img = cv2.imread(str(png))
    assert img is not None and img.shape[0] > 200 and img.shape[1] > 400
    assert img.std() > 5  # something was drawn


def test_empty_scatter_is_still_a_png(tmp_path):
    p = plot_ssim_vs_success([], tmp_path / "s.png")
    img = cv2.imread(str(p))
    assert p.read_bytes()[:8] == PNG_MAGIC and img is not None and np.isfinite(img).all()
