"""Issue 3 acceptance: on mug, a field fitted to `oracle` views at preset=smoke reaches 28 dB on
held-out ground-truth views (the metrics scan, not the training spiral)."""

import dataclasses

import jax
import pytest

from opgen_jax.cli import compose_config
from opgen_jax.generation.stage import run_generation
from opgen_jax.pipeline import load_task
from opgen_jax.world.demonstrator import record_demo

PSNR_MIN = 28.0


@pytest.mark.slow
def test_oracle_field_reaches_28_db_at_smoke(tmp_path):
    cfg = compose_config(["preset=smoke", "task=mug", "device=cpu", "generator=oracle",
                          "generator.metrics_renderer=nerf"])
    task = load_task(cfg)
    demo = record_demo(jax.random.PRNGKey(0), task, cfg.demo, device="cpu")
    nerf_cfg = dataclasses.replace(cfg.nerf, center=tuple(float(x) for x in task.object_center))
    res = run_generation(demo, task, cfg.generator, jax.random.PRNGKey(1), tmp_path, nerf_cfg=nerf_cfg, device="cpu")
    m = res["metrics"]
    assert m["renderer"] == "nerf"
    assert m["psnr"] >= PSNR_MIN, m["psnr"]
