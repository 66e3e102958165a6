"""The generation stage end to end (direct metrics), the acceptance comparison, and the Fig. 5 grid."""

import json
import tempfile

import jax
import numpy as np
import pytest

from opgen_jax.generation import (
    GenerationConfig,
    HullConfig,
    ScanConfig,
    load_views,
    run_generation,
)
from opgen_jax.generation.protocol import composite
from opgen_jax.report.figures import rendering_grid
from tests.generation.scene import mug_demo, mug_task


def _cfg(generator, **kw):
    return GenerationConfig(generator=generator, n_queries=16, radius=0.22, metrics_renderer="direct",
                            metric_rings=2, metric_per_ring=16, scan=ScanConfig(n_rings=2, per_ring=12),
                            hull=HullConfig(resolution=40), **kw)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    demo, task = mug_demo(image_size=32, motion_seconds=2.0), mug_task()
    out = {}
    for g in ("oracle", "scan", "hull", "partial", "pcd"):
        d = tmp_path_factory.mktemp(g)
        out[g] = (d, run_generation(demo, task, _cfg(g), jax.random.key(0), d, device="cpu"))
    return out


def test_stage_writes_views_and_metrics(results):
    d, r = results["hull"]
    v = load_views(d / "views.npz")
    assert v.images.shape == (16, 32, 32, 3) and v.masks.any()
    m = json.loads((d / "metrics.json").read_text())
    for k in ("psnr", "ssim", "ssim_by_azimuth", "psnr_by_azimuth", "bin_edges_deg", "ssim_opposite"):
        assert k in m
    assert len(m["ssim_by_azimuth"]) == 8 and m["renderer"] == "direct"
    assert m["hull_watertight"] and 0 < m["hull_chamfer_m"] < 0.02
    assert (d / "hull_mesh.obj").exists()
    assert r["input_indices"] == sorted(r["input_indices"]) and len(r["input_indices"]) == 5
    assert not list(d.glob(".*tmp*"))  # atomic writes leave no temporaries


def test_oracle_is_perfect_and_scan_near_perfect(results):
    assert results["oracle"][1]["metrics"]["ssim"] == pytest.approx(1.0)
    assert results["scan"][1]["metrics"]["ssim"] > 0.9


def test_generators_report_ssim_opposite_the_demo(results):
    opp = {g: r["metrics"]["ssim_opposite"] for g, (_, r) in results.items()}
    print("test mug 32 px, SSIM opposite the demo:", {k: round(v, 3) for k, v in opp.items()})
    assert all(0 < v <= 1 for v in opp.values()) and opp["oracle"] == pytest.approx(1.0)
    # the acceptance, at 32 px: the RGB-only hull beats the demo frames (partial) and comes within
    # 0.03 of the RGB-D point cloud (pcd reads the depth; the hull no longer does, issue 15)
    assert opp["hull"] > opp["partial"] and opp["hull"] > opp["pcd"] - 0.03


def _mug_opposite(image_size, **cfg_kw):
    from opgen_jax.world.demonstrator import DemoConfig, record_demo
    from opgen_jax.world.tasks import get_task

    task = get_task("mug")
    demo = record_demo(jax.random.key(0), task, DemoConfig(image_size=image_size, motion_seconds=3.0, fps=10.0),
                       device="cpu")
    opp = {}
    for g in ("hull", "partial", "pcd"):
        cfg = GenerationConfig(generator=g, radius=0.22, metrics_renderer="direct", **cfg_kw)
        r = run_generation(demo, task, cfg, jax.random.key(1), tempfile.mkdtemp(), device="cpu")
        opp[g] = r["metrics"]["ssim_opposite"]
    print(f"mug {image_size} px, SSIM opposite the demo:", {k: round(v, 3) for k, v in opp.items()})
    return opp


def test_acceptance_hull_beats_partial_and_pcd_on_mug_fast():
    """Acceptance at 48x48 on the real `mug` task: SSIM on the side opposite the demo."""
    opp = _mug_opposite(48, n_queries=16, metric_rings=2, metric_per_ring=16)
    assert opp["hull"] > opp["partial"] and opp["hull"] > opp["pcd"] - 0.03  # pcd reads depth, the hull not


def test_rendering_grid(results, tmp_path):
    rows = {}
    for g in ("oracle", "scan", "hull", "partial", "pcd"):
        v = results[g][1]["views"]
        rows["GT" if g == "oracle" else g] = composite(np.asarray(v.images)[:5], np.asarray(v.masks)[:5])
    img = rendering_grid(rows, column_labels=[f"v{i}" for i in range(5)], title="Fig. 5", path=tmp_path / "grid.png")
    assert img.dtype == np.uint8 and img.shape[0] > 5 * 64 and img.shape[1] > 5 * 64
    assert (tmp_path / "grid.png").stat().st_size > 1000
    with pytest.raises(ValueError, match="row 'b'"):
        rendering_grid({"a": rows["GT"], "b": rows["GT"][:3]})


@pytest.mark.slow
def test_acceptance_on_the_mug_task_64px():
    """Acceptance on the real `mug` task at 64x64 with a 3x24 evaluation scan."""
    opp = _mug_opposite(64, metric_rings=3, metric_per_ring=24)
    assert opp["hull"] > opp["partial"] and opp["hull"] > opp["pcd"] - 0.03  # pcd reads depth, the hull not
