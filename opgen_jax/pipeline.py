"""Stage orchestration: the run directory, the stages, their caching and timing."""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import time
from pathlib import Path

import numpy as np

from opgen_jax.config import OpgenConfig
from opgen_jax.io import atomic_path, write_json

__all__ = ["RunDir", "resolve_run_dir", "warp_device", "stage_demo", "load_task"]


def warp_device(cfg: OpgenConfig) -> str:
    """The warp device for `cfg.device` ("auto": cuda:0 when CUDA is available)."""
    if cfg.device == "cpu":
        return "cpu"
    import warp as wp

    wp.config.quiet = True
    wp.init()
    if cfg.device.startswith("cuda") or (cfg.device == "auto" and wp.is_cuda_available()):
        return "cuda:0" if cfg.device in ("auto", "cuda") else cfg.device
    return "cpu"


def resolve_run_dir(cfg: OpgenConfig, method: str = "demo") -> Path:
    if cfg.run_dir:
        return Path(cfg.run_dir)
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{cfg.task.name}-{method}-{stamp}"


@dataclasses.dataclass
class RunDir:
    """A run directory (DESIGN.md §4) with per-stage timings."""

    root: Path
    timings: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        self.root = Path(self.root)
        self.root.mkdir(parents=True, exist_ok=True)
        f = self.root / "timings.json"
        if f.exists():
            self.timings = json.loads(f.read_text())

    def path(self, *parts: str) -> Path:
        p = self.root.joinpath(*parts)
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    def write_config(self, cfg: OpgenConfig) -> None:
        from omegaconf import OmegaConf

        with atomic_path(self.root / "config.yaml") as tmp:
            tmp.write_text(OmegaConf.to_yaml(OmegaConf.structured(cfg)))

    def record(self, stage: str, seconds: float) -> None:
        self.timings[stage] = round(float(seconds), 3)
        write_json(self.timings, self.root / "timings.json")


def load_task(cfg: OpgenConfig):
    """The Task named by `cfg.task` (built-in or custom mesh)."""
    from opgen_jax.world.tasks import get_task

    return get_task(cfg.task.name, mesh_path=cfg.task.mesh, scale=cfg.task.scale, seed=cfg.seed)


def stage_demo(cfg: OpgenConfig, run: RunDir):
    """Records the scripted demonstration and writes `demo/demo.zarr` and `demo/contact_sheet.png`."""
    import jax

    from opgen_jax.demo import save_demo
    from opgen_jax.report.images import contact_sheet, save_png
    from opgen_jax.world.demonstrator import record_demo

    t0 = time.perf_counter()
    task = load_task(cfg)
    demo = record_demo(jax.random.PRNGKey(cfg.seed), task, cfg.demo, device=warp_device(cfg))
    save_demo(demo, run.path("demo", "demo.zarr"))
    idx = np.unique(np.linspace(0, demo.num_frames - 1, 24).round().astype(int))
    idx = np.unique(np.concatenate([idx, [demo.bottleneck_index]]))
    labels, colours = [], []
    for i in idx:
        phase = "skill" if i >= demo.bottleneck_index else "motion"
        labels.append(f"t={i / demo.fps:.2f}s {phase}\ng={demo.actions[i, 6]:.0f} grip={demo.gripper[i]:.0f}")
        colours.append((255, 200, 80) if phase == "skill" else (255, 255, 255))
    sheet = contact_sheet(demo.images[idx], labels, cols=8, scale=2, colours=colours,
                          title=f"{task.name}: {demo.num_frames} frames at {demo.fps:.0f} Hz, "
                                f"bottleneck at frame {demo.bottleneck_index}")
    save_png(sheet, run.path("demo", "contact_sheet.png"))
    run.record("demo", time.perf_counter() - t0)
    return demo
