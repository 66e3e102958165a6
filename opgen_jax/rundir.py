"""The run folder: its named artefacts, its stage cache, and `open_run` for whoever reads a run.

The stages write a run through `RunDir` (docs/architecture.md, "Run folder"); the report and
users read it back through `open_run(dir)`, which gives the run's config, task, demonstration,
simulator and recorded rollouts exactly as the stages had them.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import functools
import hashlib
import json
import os
import shutil
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from opgen_jax.errors import ConfigError
from opgen_jax.integrity import read_json_file, record_outputs, verify_outputs
from opgen_jax.io import atomic_path, write_json

if TYPE_CHECKING:
    from opgen_jax.config import OpgenConfig

__all__ = [
    "ARTEFACTS",
    "RunDir",
    "Run",
    "open_run",
    "load_config",
    "load_task",
    "config_key",
    "file_key",
    "run_stage",
    "resolve_run_dir",
]

# Every file or folder a run may hold, by name (relative to the run folder).
ARTEFACTS = {
    "config": "config.yaml",
    "timings": "timings.json",
    "demo": "demo/demo.zarr",
    "demo_sheet": "demo/contact_sheet.png",
    "views": "generation/views.npz",
    "generation_metrics": "generation/metrics.json",
    "grid": "generation/grid.png",
    "nerf": "nerf",
    "mesh": "mesh/object.obj",
    "trajectories": "atg/trajectories.npz",
    "atg_stats": "atg/stats.json",
    "atg_plot": "atg/trajectories.png",
    "dataset": "dataset/dataset.zarr",
    "dataset_sheet": "dataset/contact_sheet.png",
    "dataset_summary": "dataset/summary.json",
    "policy": "policy",
    "policy_metrics": "policy/metrics.json",
    "sim_nerf": "sim/nerf",
    "sim_metrics": "sim/metrics.json",
    "results": "eval/results.json",
    "rollouts": "eval/rollouts.npz",
    "report": "report/report.md",
    "videos": "report/videos",
}


def eval_folder(simulator: str = "gt") -> str:
    """The evaluation's folder for a visual simulator: `eval` for the GT renderer (the default),
    `eval_<simulator>` otherwise, so that both simulators' results of one policy stand side by side
    (each its own cached stage)."""
    return "eval" if simulator == "gt" else f"eval_{simulator}"


def eval_paths(simulator: str = "gt") -> tuple[str, str]:
    """(results.json, rollouts.npz) of `simulator`'s evaluation, relative to the run folder."""
    d = eval_folder(simulator)
    return f"{d}/results.json", f"{d}/rollouts.npz"


def resolve_run_dir(cfg: OpgenConfig, method: str = "demo") -> Path:
    """`cfg.run_dir`, or `runs/<task>-<method>-<timestamp>` when unset."""
    if cfg.run_dir:
        return Path(cfg.run_dir)
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{cfg.task.name}-{method}-{stamp}"


@dataclasses.dataclass
class RunDir:
    """A run folder being written, with its per-stage timings (docs/architecture.md)."""

    root: Path
    timings: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        self.root = Path(self.root)
        self.root.mkdir(parents=True, exist_ok=True)
        f = self.root / ARTEFACTS["timings"]
        if f.exists():
            self.timings = read_json_file(f)  # a damaged one: one line naming it (opgen_jax/integrity.py)

    def folder(self, name: str) -> Path:
        """`<run>/<name>/`, created."""
        p = self.root / name
        p.mkdir(parents=True, exist_ok=True)
        return p

    def path(self, *parts: str) -> Path:
        """`<run>/<parts...>`, its parent folder created."""
        p = self.root.joinpath(*parts)
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    def artefact(self, name: str) -> Path:
        """The path of a named artefact (`ARTEFACTS`), its parent folder created."""
        return self.path(ARTEFACTS[name])

    def write_config(self, cfg: OpgenConfig) -> None:
        from omegaconf import OmegaConf

        with atomic_path(self.root / ARTEFACTS["config"]) as tmp:
            tmp.write_text(OmegaConf.to_yaml(OmegaConf.structured(cfg)))

    def record(self, stage: str, seconds: float) -> None:
        self.timings[stage] = round(float(seconds), 3)
        write_json(self.timings, self.root / ARTEFACTS["timings"])

    # --- stage cache -------------------------------------------------------------------------
    def marker(self, stage: str) -> Path:
        return self.root / ".stages" / f"{stage}.json"

    def is_done(self, stage: str, key: str, outputs: Sequence[str]) -> bool:
        """A stage is done when its marker holds `key` and all its outputs exist."""
        m = self.marker(stage)
        if not m.exists():
            return False
        try:
            rec = json.loads(m.read_text())
            ok = rec.get("key") == key
        except json.JSONDecodeError:
            return False
        return ok and all((self.root / o).exists() for o in outputs) and \
            verify_outputs(self.root, outputs, rec.get("files"), stage=stage)  # sizes + CRCs: damage reruns

    def mark_done(self, stage: str, key: str, seconds: float, outputs: Sequence[str] = ()) -> None:
        """Written last, after every output of the stage is complete (each written atomically)."""
        write_json({"key": key, "seconds": round(seconds, 3),
                    "finished": _dt.datetime.now().isoformat(timespec="seconds"),
                    "files": record_outputs(self.root, outputs) if outputs else None}, self.marker(stage))


def config_key(*parts) -> str:
    """A short stable hash of config dataclasses / values (the stage cache key)."""

    def plain(x):
        if dataclasses.is_dataclass(x):
            return {f.name: plain(getattr(x, f.name)) for f in dataclasses.fields(x)}
        if isinstance(x, (list, tuple)):
            return [plain(v) for v in x]
        if isinstance(x, dict):
            return {str(k): plain(v) for k, v in sorted(x.items())}
        if isinstance(x, np.ndarray):
            return x.tolist()
        return x

    blob = json.dumps([plain(p) for p in parts], sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def file_key(path: str) -> str:
    """Cache key of a user's dataset: its path, size and modification time."""
    p = Path(path)
    if not p.exists():
        return f"missing:{p}"
    files = [p] if p.is_file() else sorted(q for q in p.rglob("*") if q.is_file())
    return config_key(str(p.resolve()), [(str(f.relative_to(p)) if f != p else "", f.stat().st_size,
                                          f.stat().st_mtime_ns) for f in files])


def _remove_stale_temporaries(root: Path, outputs: Sequence[str]) -> None:
    """Removes what a killed earlier attempt left half-written (`atomic_path` temporaries)."""
    for o in outputs:
        target = root / o
        for stale in target.parent.glob(f".{target.name}.*-*"):
            if ".tmp-" in stale.name or ".old-" in stale.name:
                shutil.rmtree(stale, ignore_errors=True) if stale.is_dir() else stale.unlink(missing_ok=True)


def _recorded_key(path: Path) -> str | None:
    try:
        return json.loads(path.read_text()).get("key")
    except (OSError, json.JSONDecodeError):
        return None


def run_stage(run: RunDir, stage: str, key: str, outputs: Sequence[str], fn: Callable[[], object],
              *, log: Callable[[str], None] = print, resumable: Sequence[str] = ()) -> bool:
    """Runs `fn` unless the cached output for `key` is complete; records its time.

    Args:
      resumable: folders holding the stage's partial state (training checkpoints): `fn` resumes
        from them after a kill under the same key, and they are cleared first when the last
        attempt or the finished stage had another key (a changed option trains afresh).

    Returns:
      True when the stage ran, False when it was reused.
    """
    if run.is_done(stage, key, outputs):
        log(f"[{stage}] reusing {', '.join(outputs)} (cache key {key})")
        return False
    log(f"[{stage}] running")
    _remove_stale_temporaries(run.root, outputs)
    started = run.root / ".stages" / f"{stage}.started.json"
    prev = _recorded_key(started) if started.exists() else _recorded_key(run.marker(stage))
    if resumable and prev is not None and prev != key:
        for r in resumable:
            shutil.rmtree(run.root / r, ignore_errors=True)
        log(f"[{stage}] cleared {', '.join(resumable)}: they belonged to another configuration")
    write_json({"key": key}, started)
    t0 = time.perf_counter()
    fn()
    dt = time.perf_counter() - t0
    run.record(stage, dt)
    run.mark_done(stage, key, dt, outputs)
    log(f"[{stage}] done in {dt:.1f} s")
    return True


# --- reading a run -------------------------------------------------------------------------

def load_task(cfg: OpgenConfig):
    """The Task named by `cfg.task` (built-in or custom mesh), as every stage and reader builds it."""
    from opgen_jax.world.tasks import get_task

    return get_task(cfg.task.name, mesh_path=cfg.task.mesh, scale=cfg.task.scale, seed=cfg.seed)


# Config keys an older version wrote that no longer exist; `load_config` drops them, so that the
# run folders made then still read back (their artefacts are what those values made).
RETIRED_KEYS = (
    ("atg", "arm_blend"),  # 2026-12-21: the arm's joint path no longer blends into the goal (atg.arm)
)


def load_config(run_dir: str | os.PathLike) -> OpgenConfig:
    """The typed config of a run, from its `config.yaml` over the schema's defaults (less the
    `RETIRED_KEYS`).

    A config written before methods were configs (no `method_spec`) gets the spec of its
    method's file in opgen_jax/configs/method/.

    Raises:
      FileNotFoundError: the run has no config.yaml.
      ConfigError: it holds keys or values the schema does not know.
    """
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from opgen_jax.config import schema, to_library
    from opgen_jax.methods import METHOD_DIR

    path = Path(run_dir) / ARTEFACTS["config"]
    if not path.exists():
        raise FileNotFoundError(f"{path} does not exist: not a run folder (or an unfinished one)")
    try:
        raw = OmegaConf.load(path)
        for group, key in RETIRED_KEYS:  # written by an older version; the schema no longer has them
            if key in raw.get(group, {}):
                raw[group].pop(key)
        layers = [schema()]
        method_file = METHOD_DIR / f"{raw.get('method', 'op_gen')}.yaml"
        if "method_spec" not in raw and method_file.exists():
            layers.append(OmegaConf.masked_copy(OmegaConf.load(method_file), ["method_spec"]))
        cfg = OmegaConf.merge(*layers, raw)
        return to_library(OmegaConf.to_object(cfg))
    except (OmegaConfBaseException, ValueError) as e:
        raise ConfigError(f"{path}: {str(e).splitlines()[0]}") from None


@dataclasses.dataclass
class Run:
    """A finished (or partly finished) run, read back; each part is loaded on first use.

    Attributes:
      root: the run folder.
    """

    root: Path

    def path(self, name: str) -> Path:
        """The path of a named artefact (`ARTEFACTS`); it may not exist."""
        return self.root / ARTEFACTS[name]

    def has(self, name: str) -> bool:
        return self.path(name).exists()

    @functools.cached_property
    def config(self) -> OpgenConfig:
        return load_config(self.root)

    @functools.cached_property
    def task(self):
        """The run's task, built from its config as the stages built it."""
        return load_task(self.config)

    @functools.cached_property
    def demo(self):
        from opgen_jax.demo import load_demo

        return load_demo(self.path("demo"))

    @functools.cached_property
    def results(self) -> dict:
        return json.loads(self.path("results").read_text())

    @functools.cached_property
    def device(self) -> str:
        from opgen_jax.renderers import warp_device

        return warp_device(self.config)

    @functools.cached_property
    def simulator(self):
        """The visual simulator the run was evaluated in (`eval.simulator`: gt, or the full-scan field)."""
        from opgen_jax.renderers import make_simulator

        field = None
        if self.config.eval.simulator == "nerf":
            from opgen_jax import nerf

            field = nerf.load_field(self.path("sim_nerf"))
        return make_simulator(self.config.eval.simulator, self.task, self.demo, self.device, field=field)

    def rollouts(self) -> dict[str, dict[str, np.ndarray]]:
        """The rollouts the evaluation recorded (`eval/rollouts.npz`), by start set: each a dict of
        `frames (R, T, H, W, 3)` uint8 as the policy saw them, `poses (R, T, 7)`, `steps`, `success`,
        `closed` `(R,)`, and `distance (R, T)` to the bottleneck, m.

        Raises:
          FileNotFoundError: the evaluation has not run (or ran before it recorded rollouts).
        """
        p = self.path("rollouts")
        if not p.exists():
            raise FileNotFoundError(f"{p} does not exist: the run's evaluation has not recorded rollouts "
                                    f"(rerun `opgen eval run_dir={self.root}`)")
        out: dict = {}
        with np.load(p, allow_pickle=False) as z:
            for k in z.files:
                which, name = k.split("/", 1)
                out.setdefault(which, {})[name] = z[k]
        return out


def open_run(run_dir: str | os.PathLike) -> Run:
    """Opens a run folder for reading: `run.config`, `run.task`, `run.demo`, `run.simulator`,
    `run.results`, `run.rollouts()` (each loaded when first used).

    Raises:
      FileNotFoundError: `run_dir` is not a folder.
    """
    root = Path(run_dir)
    if not root.is_dir():
        raise FileNotFoundError(f"{root} is not a run folder")
    return Run(root)
