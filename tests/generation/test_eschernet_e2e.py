"""`opgen run preset=smoke generator=eschernet` end to end, EscherNet played by its twin."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from opgen_jax.compose import CONFIG_DIR
from opgen_jax.config import _mirror, to_library
from opgen_jax.generation.config import GenerationConfig

TWIN = Path(__file__).parent / "twins" / "eschernet"
CONFIGS = CONFIG_DIR / "generator"


@pytest.mark.parametrize("name", ["eschernet", "zero123pp"])
def test_generator_group_file_composes_under_generator(name):
    node = OmegaConf.merge(OmegaConf.structured(_mirror(GenerationConfig)), OmegaConf.load(CONFIGS / f"{name}.yaml"))
    cfg = to_library(OmegaConf.to_object(node))
    assert isinstance(cfg, GenerationConfig) and cfg.generator == name
    sub = getattr(cfg, name)
    assert sub == type(sub)()  # the file spells out the defaults, nothing else
    sub.validate()


@pytest.mark.slow
def test_opgen_run_smoke_with_the_eschernet_twin(tmp_path):
    run = tmp_path / "run"
    env = dict(os.environ, JAX_PLATFORMS="cpu", PYTHONPATH=str(Path(__file__).parents[2]))
    r = subprocess.run([sys.executable, "-m", "opgen_jax.cli", "run", "preset=smoke", "device=cpu",
                        "generator=eschernet", f"generator.eschernet.repo={TWIN}",
                        "generator.eschernet.resolution=128", f"run_dir={run}"],
                       capture_output=True, text=True, env=env, timeout=3000)
    assert r.returncode == 0, r.stderr[-3000:]
    m = json.loads((run / "generation" / "metrics.json").read_text())
    assert m["generator"] == "eschernet" and m["renderer"] == "nerf"
    assert (run / "eval" / "results.json").exists() and (run / "report" / "report.md").exists()
    print("eschernet twin, smoke run: generation PSNR", m["psnr"], "SSIM", m["ssim"])
