"""Stage orchestration: the run directory, the stages, their caching and timing."""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import json
import shutil
import time
import zlib
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from opgen_jax.config import OpgenConfig
from opgen_jax.errors import ConfigError
from opgen_jax.evaluate.config import SIMULATORS, physics_backend
from opgen_jax.io import atomic_path, write_json

__all__ = [
    "METHODS",
    "MethodSpec",
    "Pipeline",
    "RunDir",
    "config_key",
    "method_spec",
    "run_stage",
    "resolve_run_dir",
    "warp_device",
    "stage_demo",
    "load_task",
]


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

    def folder(self, name: str) -> Path:
        """`<run>/<name>/`, created."""
        p = self.root / name
        p.mkdir(parents=True, exist_ok=True)
        return p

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

    # --- stage cache -------------------------------------------------------------------------
    def marker(self, stage: str) -> Path:
        return self.root / ".stages" / f"{stage}.json"

    def is_done(self, stage: str, key: str, outputs: Sequence[str]) -> bool:
        """A stage is done when its marker holds `key` and all its outputs exist."""
        m = self.marker(stage)
        if not m.exists():
            return False
        try:
            ok = json.loads(m.read_text()).get("key") == key
        except json.JSONDecodeError:
            return False
        return ok and all((self.root / o).exists() for o in outputs)

    def mark_done(self, stage: str, key: str, seconds: float) -> None:
        """Written last, after every output of the stage is complete (each written atomically)."""
        write_json({"key": key, "seconds": round(seconds, 3),
                    "finished": _dt.datetime.now().isoformat(timespec="seconds")}, self.marker(stage))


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


def _remove_stale_temporaries(root: Path, outputs: Sequence[str]) -> None:
    """Removes what a killed earlier attempt left half-written (`atomic_path` temporaries)."""
    import shutil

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
    run.mark_done(stage, key, dt)
    log(f"[{stage}] done in {dt:.1f} s")
    return True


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


# --- methods (paper Table I) -----------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class MethodSpec:
    """What a method of Table I does with the demonstration.

    Attributes:
      generator: novel-view generator ("" = the config's `generator.generator`), None = no views.
      renderer: what renders the augmented views: "field", "generator", "gt" or None (no ATG:
        the demonstration's own frames are the dataset).
      policy: whether a policy is trained (GGMP plans and executes open loop instead).
    """

    generator: str | None
    renderer: str | None
    policy: bool = True


METHODS = {
    "no_aug": MethodSpec(generator=None, renderer=None),
    "op_pcd": MethodSpec(generator="pcd", renderer="generator"),
    "spartn": MethodSpec(generator="partial", renderer="field"),
    "op_gen": MethodSpec(generator="", renderer="field"),
    "ub": MethodSpec(generator="scan", renderer="field"),
    "ggmp": MethodSpec(generator="", renderer=None, policy=False),
}


AUGMENT_RENDERERS = ("field", "mesh", "gt", "generator")


def method_spec(name: str) -> MethodSpec:
    if name not in METHODS:
        raise ConfigError(f"unknown method '{name}'; valid: {', '.join(METHODS)}")
    return METHODS[name]


def generator_name(cfg: OpgenConfig) -> str | None:
    spec = method_spec(cfg.method)
    if spec.generator is None:
        return None
    return spec.generator or cfg.generator.generator


def _key(cfg: OpgenConfig, stage: str):
    import jax

    return jax.random.fold_in(jax.random.PRNGKey(cfg.seed), zlib.crc32(stage.encode()))


# --- the stages --------------------------------------------------------------------------------

class Pipeline:
    """Runs the stages of one run directory, each cached by the hash of what it depends on."""

    def __init__(self, cfg: OpgenConfig, run: RunDir, *, log: Callable[[str], None] = print):
        self.cfg, self.run, self.log = cfg, run, log
        self.device = warp_device(cfg)
        self.spec = method_spec(cfg.method)
        if cfg.augment.renderer not in AUGMENT_RENDERERS:
            raise ConfigError(f"unknown augment.renderer '{cfg.augment.renderer}'; valid: {', '.join(AUGMENT_RENDERERS)}")
        if cfg.eval.simulator not in SIMULATORS:
            raise ConfigError(f"eval.simulator={cfg.eval.simulator!r} is unknown; use one of {SIMULATORS}")
        physics_backend(cfg.eval.physics)  # an unknown eval.physics.backend fails here, not after training
        self._task = None
        k_task = config_key(cfg.task, cfg.seed)
        k_demo = config_key(k_task, cfg.demo)
        gen = generator_name(cfg)
        k_gen = config_key(k_demo, gen, cfg.generator if gen else None, cfg.nerf if gen else None, cfg.mesh_resolution)
        k_atg = config_key(k_gen, cfg.sdf, cfg.atg, cfg.augment.num_points, cfg.task)
        k_data = config_key(k_atg, cfg.augment, self.spec)
        # policy.group schedules the training only (the same files either way): not in the key
        k_policy = config_key(k_data if not cfg.dataset else _file_key(cfg.dataset),
                              {k: v for k, v in dataclasses.asdict(cfg.policy).items() if k != "group"})
        # the paper's simulator (eval.simulator=nerf): a field fitted to the full GT scan
        scan_cfg = dataclasses.replace(cfg.generator, generator="scan")
        k_sim = config_key(k_demo, scan_cfg, cfg.nerf)
        k_eval = config_key(k_policy, cfg.eval, cfg.ggmp if cfg.method == "ggmp" else None,
                            k_sim if cfg.eval.simulator == "nerf" else None)
        self.keys = {"demo": k_demo, "generate": k_gen, "atg": k_atg, "dataset": k_data,
                     "policy": k_policy, "simfield": k_sim, "eval": k_eval}

    # cached artefacts ----------------------------------------------------------------------
    @property
    def task(self):
        if self._task is None:
            self._task = load_task(self.cfg)
        return self._task

    def demo(self):
        from opgen_jax.demo import load_demo

        run_stage(self.run, "demo", self.keys["demo"], ["demo/demo.zarr"],
                  lambda: stage_demo(self.cfg, self.run), log=self.log)
        return load_demo(self.run.root / "demo" / "demo.zarr")

    def generate(self) -> None:
        """Views from the method's generator, a field fitted to them, and its mesh."""
        name = generator_name(self.cfg)
        if name is None:
            return
        run_stage(self.run, "generate", self.keys["generate"],
                  ["generation/views.npz", "nerf", "mesh/object.obj"], self._generate, log=self.log)

    def _generate(self) -> None:
        import jax

        from opgen_jax import nerf
        from opgen_jax.generation.stage import run_generation
        from opgen_jax.mesh import export_obj, extract_mesh, mesh_report

        demo = self.demo()
        gcfg = dataclasses.replace(self.cfg.generator, generator=generator_name(self.cfg))
        k_gen, k_fit = jax.random.split(_key(self.cfg, "generate"))
        res = run_generation(demo, self.task, gcfg, k_gen, self.run.folder("generation"),
                             nerf_cfg=self.nerf_cfg(), device=self.device)
        field = res.get("field")
        if field is None:
            self.log(f"[generate] fitting the radiance field to {res['n_views']} views")
            field = nerf.fit(res["views"], self.nerf_cfg(), k_fit)
        nerf.save_field(field, self.run.path("nerf"))
        mesh = extract_mesh(field, resolution=self.cfg.mesh_resolution)
        export_obj(mesh, self.run.path("mesh", "object.obj"))
        rep = mesh_report(mesh)
        metrics = dict(res.get("metrics") or {})
        metrics["mesh"] = dataclasses.asdict(rep)
        from opgen_jax.mesh import chamfer_distance

        metrics["mesh"]["chamfer_to_true_m"] = float(chamfer_distance(mesh, self.task.mesh))
        metrics["timings"] = res.get("timings", {})
        write_json(metrics, self.run.path("generation", "metrics.json"))

    def nerf_cfg(self):
        """The field config with its scene box around the demo's object centre."""
        c = self.cfg.nerf
        center = tuple(float(x) for x in np.asarray(self.task.object_center))
        return dataclasses.replace(c, center=center)

    def mesh(self):
        import trimesh

        return trimesh.load(self.run.root / "mesh" / "object.obj", force="mesh", process=False)

    def atg(self) -> None:
        if self.spec.renderer is None:
            return
        self.generate()
        run_stage(self.run, "atg", self.keys["atg"], ["atg/trajectories.npz", "atg/stats.json"],
                  self._atg, log=self.log)

    def planning_task(self, demo):
        """The task as the method knows it: the generated mesh, the demo's bottleneck and centre."""
        return dataclasses.replace(self.task, mesh=self.mesh(), bottleneck=np.asarray(demo.bottleneck_pose, np.float64),
                                   object_center=np.asarray(demo.object_center, np.float64))

    def _atg(self) -> None:
        from opgen_jax.atg import generate_trajectories
        from opgen_jax.collision import WarpMesh, bake_sdf
        from opgen_jax.report.plots import plot_trajectories_3d

        demo = self.demo()
        ptask = self.planning_task(demo)
        sdf = bake_sdf(ptask.mesh, voxel_size=self.cfg.sdf.voxel_size, padding=self.cfg.sdf.padding,
                       device=self.device, sign=self.cfg.sdf.sign)
        handle = WarpMesh(ptask.mesh, device=self.device, sign=self.cfg.sdf.sign)
        acfg = dataclasses.replace(self.cfg.atg, num_points=self.cfg.augment.num_points)
        trajs, stats = generate_trajectories(_key(self.cfg, "atg"), ptask, sdf, handle, acfg, demo.T_eef_cam)
        stats = dict(stats)
        # the planner saw the generated mesh; what counts is the true object (issue 4)
        stats["collision_fraction_planning_mesh"] = stats.pop("collision_fraction")
        stats["collision_fraction"] = true_collision_fraction(self.task.mesh, np.asarray(trajs.poses),
                                                              device=self.device)
        arrays = {k: np.asarray(getattr(trajs, k)) for k in ("poses", "episode_ends", "starts", "anchors", "lengths")}
        with atomic_path(self.run.path("atg", "trajectories.npz")) as tmp:
            with open(tmp, "wb") as f:
                np.savez_compressed(f, **arrays)
        write_json(stats, self.run.path("atg", "stats.json"))
        plot_trajectories_3d(self.run.path("atg", "trajectories.png"), ptask.mesh, arrays["poses"],
                             arrays["episode_ends"], anchors=arrays["anchors"], bottleneck=ptask.bottleneck,
                             title=f"{self.cfg.task.name}: {self.cfg.atg.variant}, {len(arrays['episode_ends'])} "
                                   f"trajectories, {len(arrays['poses'])} points")

    def dataset(self) -> None:
        if not self.spec.policy:
            return
        self.atg()
        run_stage(self.run, "dataset", self.keys["dataset"], ["dataset/dataset.zarr"], self._dataset, log=self.log)

    def render_fn(self, demo):
        """The renderer of augmented views for this method (DESIGN.md §5).

        `augment.renderer`: "field" keeps the method's own renderer (the fitted field for spartn,
        op_gen and ub; the generator for op_pcd); "mesh" renders the field through its extracted,
        radiance-coloured mesh with the warp ray caster instead (about 300x faster on a CPU; the
        cpu and smoke presets use it), where the method would use the field; "gt" and "generator"
        override every method.
        """
        choice = self.cfg.augment.renderer
        renderer = self.spec.renderer if choice in ("field", "mesh") else choice
        if renderer == "field" and choice == "mesh":
            return field_mesh_renderer(self.mesh(), self.device)
        if renderer == "field":
            from opgen_jax import nerf

            field = nerf.load_field(self.run.root / "nerf")

            def render_field(cams):
                rgb, _, _ = nerf.render(field, cams)
                return nerf.to_uint8(rgb)

            return render_field
        if renderer == "gt":
            return gt_segmented_renderer(self.task.mesh, self.device)
        if renderer == "generator":
            from opgen_jax.demo import segment_object
            from opgen_jax.generation import get_generator
            from opgen_jax.generation.select import input_views, select_input_frames

            gcfg = dataclasses.replace(self.cfg.generator, generator=generator_name(self.cfg))
            gen = get_generator(gcfg.generator, gcfg, task=self.task, device=self.device)
            inputs = input_views(demo, select_input_frames(demo, gcfg.n_inputs))
            key = _key(self.cfg, "render")

            def render_gen(cams):
                v = gen.generate(inputs, cams, key)
                return segment_object(np.asarray(v.images), np.asarray(v.masks))

            return render_gen
        raise ConfigError(f"unknown augment.renderer '{renderer}'; valid: {', '.join(AUGMENT_RENDERERS)}")

    def _dataset(self) -> None:
        from opgen_jax.augment.stage import build_dataset
        from opgen_jax.demo import segment_object
        from opgen_jax.report.images import contact_sheet, save_png

        demo = self.demo()
        common = dict(bottleneck=np.asarray(demo.bottleneck_pose), T_eef_cam=demo.T_eef_cam,
                      intrinsics=demo.intrinsics, cfg=self.cfg.augment)
        out = self.run.path("dataset", "dataset.zarr")
        attrs = {"task": self.cfg.task.name, "method": self.cfg.method, "variant": self.cfg.atg.variant}
        if self.spec.renderer is None:  # no_aug: the demo's own motion phase
            b = demo.bottleneck_index + 1
            images = segment_object(demo.images[:b], demo.masks[:b])
            summary = build_dataset(out, demo.eef_poses[:b], np.array([b]), render_fn=None, images=images,
                                    attrs=attrs, **common)
        else:
            with np.load(self.run.root / "atg" / "trajectories.npz") as z:
                poses, ends = z["poses"], z["episode_ends"]
            summary = build_dataset(out, poses, ends, render_fn=self.render_fn(demo), attrs=attrs, **common)
        from opgen_jax.augment.dataset import load_dataset

        ds = load_dataset(out)
        idx = np.linspace(0, len(ds.img) - 1, min(32, len(ds.img))).round().astype(int)
        labels = [f"#{i} g={ds.action[i, 0, 6]:.0f}\nw={ds.weight[i]:.2f}" for i in idx]
        save_png(contact_sheet(ds.img[idx], labels, cols=8, scale=2,
                               title=f"{self.cfg.method}: {len(ds.img)} samples, "
                                     f"{summary['near_fraction'] * 100:.1f}% near the bottleneck"),
                 self.run.path("dataset", "contact_sheet.png"))
        write_json(summary, self.run.path("dataset", "summary.json"))

    def dataset_path(self) -> Path:
        return Path(self.cfg.dataset) if self.cfg.dataset else self.run.root / "dataset" / "dataset.zarr"

    def _check_given_dataset(self) -> None:
        if self.cfg.dataset and not Path(self.cfg.dataset).exists():
            raise ConfigError(f"dataset={self.cfg.dataset}: no such file or folder")

    def policy(self) -> None:
        if not self.spec.policy:
            return
        self._check_given_dataset()
        if not self.cfg.dataset:
            self.dataset()
        run_stage(self.run, "policy", self.keys["policy"], ["policy/metrics.json"], self._policy, log=self.log,
                  resumable=["policy"])

    def check_trainable(self) -> None:
        """Raises ConfigError unless the policy can be trained right away: a method with a policy,
        and its dataset at hand (`dataset=` or this run's finished dataset stage)."""
        if not self.spec.policy:
            raise ConfigError(f"method={self.cfg.method} trains no policy")
        self._check_given_dataset()
        if not self.cfg.dataset and not self.run.is_done("dataset", self.keys["dataset"], ["dataset/dataset.zarr"]):
            raise ConfigError(f"{self.run.root}: its dataset stage is not done (or was made with other options); "
                              f"several processes only train: run `opgen augment run_dir={self.run.root}` in one "
                              "process first, with the same options")

    def train_processes(self) -> None:
        """The policy stage when several processes were joined (`opgen_jax.distributed`): every
        process trains, process 0 alone keeps the stage cache and writes files. Only training is
        spread: call `check_trainable` first (before the processes join, so that a missing dataset
        stops every one of them at once)."""
        from opgen_jax.distributed import is_primary

        if is_primary():
            self.policy()  # the stage bookkeeping, then train_policy, where the other processes wait
        elif not self.run.is_done("policy", self.keys["policy"], ["policy/metrics.json"]):
            self._policy()

    def before_policy(self) -> None:
        """The stages the policy stage needs, run (or reused) without training: this run's dataset
        (nothing for a given `dataset=` or a method without a policy)."""
        if self.spec.policy:
            self._check_given_dataset()
            if not self.cfg.dataset:
                self.dataset()

    def _policy(self) -> None:
        from opgen_jax.policy import train_policy

        train_policy(self.dataset_path(), self.run.folder("policy"),
                     self.cfg.policy, _key(self.cfg, "policy"))

    @staticmethod
    def policy_groups(pipes: Sequence[Pipeline], *, log: Callable[[str], None] = print) -> None:
        """The policy stage of several runs trained together (`policy.group`, docs/grouped-training.md):
        runs whose stage is not done (and whose `policy.group` is not off) are partitioned by `opgen_jax.policy.group.partition` and each
        group trained as one vmapped program; every run's stage is then cached as if trained alone.
        Call `before_policy` on each first."""
        from opgen_jax.policy.group import partition, train_group

        todo = [p for p in pipes if p.spec.policy and p.cfg.policy.group_size() is not None
                and not p.run.is_done("policy", p.keys["policy"], ["policy/metrics.json"])]
        bounded = [p.cfg.policy.group_size() for p in todo if p.cfg.policy.group_size()]
        for idx in partition([p.cfg.policy for p in todo], max_size=min(bounded, default=0)):
            group = [todo[i] for i in idx]
            log(f"[policy] training a group of {len(group)}: {', '.join(str(p.run.root) for p in group)}")

            def train(group=group):
                train_group([p.dataset_path() for p in group], [p.run.folder("policy") for p in group],
                            [p.cfg.policy for p in group], [_key(p.cfg, "policy") for p in group])

            # each run's stage bookkeeping (markers, timings, clearing a changed key) around one training
            for p in reversed(group):
                def train(p=p, inner=train):
                    run_stage(p.run, "policy", p.keys["policy"], ["policy/metrics.json"], inner, log=p.log,
                              resumable=["policy"])
            train()

    def evaluate(self) -> dict:
        self.policy()
        if not self.spec.policy:
            self.generate()  # GGMP plans on the generated model instead of learning a policy
        if self.cfg.eval.simulator == "nerf":
            self.sim_field()
        run_stage(self.run, "eval", self.keys["eval"], ["eval/results.json"], self._evaluate, log=self.log)
        return json.loads((self.run.root / "eval" / "results.json").read_text())

    def sim_field(self):
        """The paper's visual simulator: a field fitted to the full ground-truth scan (~600 views
        at paper scale), cached in `sim/nerf` with its fidelity in `sim/metrics.json`."""
        from opgen_jax import nerf

        run_stage(self.run, "simfield", self.keys["simfield"], ["sim/nerf", "sim/metrics.json"],
                  self._sim_field, log=self.log)
        return nerf.load_field(self.run.root / "sim" / "nerf")

    def _sim_field(self) -> None:
        import jax

        from opgen_jax import nerf
        from opgen_jax.demo import segment_object
        from opgen_jax.generation import get_generator
        from opgen_jax.generation.metrics import psnr
        from opgen_jax.generation.stage import generation_inputs
        from opgen_jax.geometry import Cameras

        demo = self.demo()
        gcfg = dataclasses.replace(self.cfg.generator, generator="scan")
        k_gen, k_fit = jax.random.split(_key(self.cfg, "simfield"))
        _, inputs, queries, _, _ = generation_inputs(demo, gcfg)
        views = get_generator("scan", gcfg, task=self.task, device=self.device).generate(inputs, queries, k_gen)
        self.log(f"[simfield] fitting the simulator's field to {len(views)} ground-truth scan views")
        field = nerf.fit(views, self.nerf_cfg(), k_fit)
        # fidelity where it matters: the demo's own (segmented, ground-truth) frames
        idx = np.linspace(0, len(demo.images) - 1, min(16, len(demo.images))).round().astype(int)
        rgb, _, _ = nerf.render(field, Cameras(poses=np.asarray(demo.cam_poses[idx], np.float32),
                                                intrinsics=demo.intrinsics))
        ref = segment_object(demo.images[idx], demo.masks[idx])
        pooled = float(psnr(nerf.to_uint8(rgb).reshape(1, -1), ref.reshape(1, -1))[0])  # over all frames
        nerf.save_field(field, self.run.path("sim", "nerf"))
        write_json({"n_views": len(views), "psnr_demo_frames": pooled, "n_frames": len(idx)},
                   self.run.path("sim", "metrics.json"))

    def simulator(self, demo):
        """The visual simulator named by `eval.simulator`: "gt" (warp, the true mesh) or "nerf"."""
        from opgen_jax.evaluate import Simulator

        if self.cfg.eval.simulator == "nerf":
            from opgen_jax import nerf

            field = self.sim_field()

            def render_field(cams):
                rgb, _, alpha = nerf.render(field, cams)
                return np.asarray(nerf.to_uint8(rgb)), np.asarray(alpha) > 0.5

            return Simulator.from_render_fn(render_field, demo.T_eef_cam, demo.intrinsics, mesh=self.task.mesh,
                                            name="nerf")
        return Simulator.from_render_fn(gt_segmented_renderer(self.task.mesh, self.device, with_masks=True),
                                        demo.T_eef_cam, demo.intrinsics, mesh=self.task.mesh, name="gt")

    def _evaluate(self) -> None:
        from opgen_jax.evaluate import evaluate_policy

        demo = self.demo()
        sim = self.simulator(demo)
        if self.spec.policy:
            from opgen_jax.policy import Policy

            policy = Policy.load(self.run.root / "policy")
            policy_fn = policy.act
        else:
            policy_fn = self.ggmp_policy(demo)
        res = evaluate_policy(policy_fn, self.task, self.cfg.eval, _key(self.cfg, "eval"), simulator=sim,
                              T_eef_cam=demo.T_eef_cam, intrinsics=demo.intrinsics)
        out = {"task": self.cfg.task.name, "method": self.cfg.method, "generator": generator_name(self.cfg),
               "variant": self.cfg.atg.variant, "seed": self.cfg.seed, **res,
               "timings": {**(res.get("timings") or {}), "stages": dict(self.run.timings)}}
        write_json(out, self.run.path("eval", "results.json"))

    def ggmp_policy(self, demo):
        """GGMP (paper §IV): start pose by render-and-compare against the generated field, a plan
        on the generated mesh, executed open loop."""
        from opgen_jax import nerf
        from opgen_jax.evaluate.ggmp import make_ggmp_policy

        field = nerf.load_field(self.run.root / "nerf")
        g = self.cfg.ggmp

        def render_model(cams):
            rgb, _, _ = nerf.render(field, cams)
            return nerf.to_uint8(rgb)

        return make_ggmp_policy(render_model, self.mesh(), np.asarray(demo.bottleneck_pose),
                                np.asarray(demo.object_center), demo.T_eef_cam, demo.intrinsics,
                                self.task.workspace, self.cfg.atg, _key(self.cfg, "ggmp"), device=self.device,
                                max_steps=self.cfg.eval.max_steps, sdf_cfg=self.cfg.sdf,
                                n_candidates=g.n_candidates, refine_iters=g.refine_iters, n_local=g.n_local,
                                n_rescale=min(g.n_rescale, g.n_candidates))


def _file_key(path: str) -> str:
    """Cache key of a user's dataset: its path, size and modification time."""
    p = Path(path)
    if not p.exists():
        return f"missing:{p}"
    files = [p] if p.is_file() else sorted(q for q in p.rglob("*") if q.is_file())
    return config_key(str(p.resolve()), [(str(f.relative_to(p)) if f != p else "", f.stat().st_size,
                                          f.stat().st_mtime_ns) for f in files])


def gt_segmented_renderer(mesh, device, *, with_masks: bool = False, unlit: bool = False):
    """The ground-truth renderer, the object segmented onto the constant background.

    `unlit`: colours as stored (ambient 1, no shadows), for meshes whose colours already hold the
    shading, such as a field's radiance-coloured mesh.
    """
    from opgen_jax.demo import SEGMENT_BACKGROUND, segment_object
    from opgen_jax.world.render import build_scene, render, render_devices, render_segmented_split

    scene = build_scene(mesh, device=device)
    light = dict(ambient=1.0, shadows=False) if unlit else {}
    # The dataset's images are spread over every GPU of the host (one scene copy per card).
    copies = [scene] if with_masks else [scene] + [build_scene(mesh, device=d) for d in render_devices(device)[1:]]

    def fn(cams):
        if not with_masks:  # composed on the device; only the images come back (the dataset's path)
            return render_segmented_split(copies, cams, fill=SEGMENT_BACKGROUND, **light)
        out = render(scene, cams, **light)
        return segment_object(out.rgb, out.mask, SEGMENT_BACKGROUND), out.mask

    return fn


def field_mesh_renderer(mesh, device):
    """Renders a radiance field's extracted, radiance-coloured mesh as the field would look:
    unlit, the object segmented onto the constant background like the field's own renders."""
    return gt_segmented_renderer(mesh, device, unlit=True)


def true_collision_fraction(mesh, eef_poses: np.ndarray, *, device: str, margin: float = 0.0) -> float:
    """Share of poses at which any EEF sphere penetrates the TRUE object (exact warp query)."""
    import jax.numpy as jnp

    from opgen_jax.collision import WarpMesh, eef_sphere_centres, eef_spheres, query_sdf

    spheres = eef_spheres()
    handle = WarpMesh(mesh, device=device)
    centres = np.asarray(eef_sphere_centres(jnp.asarray(eef_poses, jnp.float32), spheres))  # (K, S, 3)
    d = np.asarray(query_sdf(centres.reshape(-1, 3), handle, impl="warp")).reshape(centres.shape[:-1])
    clear = d - np.asarray(spheres.radii)[None]
    return float(np.mean(np.any(clear < -margin, axis=-1)))
