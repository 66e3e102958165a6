"""Stage orchestration: which stages a run needs, in which order, each cached by what it depends on.

The run folder and its cache are `opgen_jax.rundir`, the method table `opgen_jax.methods`, the
shared renderers `opgen_jax.renderers`, stage bodies without state `opgen_jax.stages`.

Over 400 lines: `Pipeline` is the stage graph itself, one method per stage and its cache key; the
evaluation-only geometry measurement of the training images and the grouped policy stage need the
run's own renderers and keys, so they stay beside the stages they measure and schedule.
"""

from __future__ import annotations

import dataclasses
import json
import zlib
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from opgen_jax.config import OpgenConfig
from opgen_jax.errors import ConfigError
from opgen_jax.evaluate.config import SIMULATORS, physics_backend
from opgen_jax.io import atomic_path, write_json
from opgen_jax.methods import AUGMENT_RENDERERS, MethodSpec, generator_name, validate_method
from opgen_jax.policy.config import SCHEDULE_FIELDS
from opgen_jax.renderers import (
    field_mesh_renderer,
    field_renderer,
    gt_segmented_renderer,
    make_simulator,
    warp_device,
)
from opgen_jax.rundir import (
    RunDir,
    config_key,
    eval_folder,
    eval_paths,
    load_task,
    resolve_run_dir,
    run_stage,
)
from opgen_jax.rundir import file_key as _file_key
from opgen_jax.stages import (
    dataset_contact_sheet,
    fit_sim_field,
    record_rollouts,
    stage_demo,
    true_collision_fraction,
)

__all__ = [
    "Pipeline",
    "RunDir",
    "config_key",
    "method_spec",
    "run_stage",
    "resolve_run_dir",
    "warp_device",
    "stage_demo",
    "load_task",
    "gt_segmented_renderer",
    "field_mesh_renderer",
]


def method_spec(cfg: OpgenConfig) -> MethodSpec:
    """The run's method spec (configs/method/<name>.yaml), checked."""
    validate_method(cfg.method, cfg.method_spec)
    return cfg.method_spec


def _key(cfg: OpgenConfig, stage: str):
    import jax

    return jax.random.fold_in(jax.random.PRNGKey(cfg.seed), zlib.crc32(stage.encode()))


# --- the stages --------------------------------------------------------------------------------

class Pipeline:
    """Runs the stages of one run directory, each cached by the hash of what it depends on."""

    def __init__(self, cfg: OpgenConfig, run: RunDir, *, log: Callable[[str], None] = print):
        self.cfg, self.run, self.log = cfg, run, log
        self.device = warp_device(cfg)
        self.spec = method_spec(cfg)
        if cfg.augment.renderer not in AUGMENT_RENDERERS:
            raise ConfigError(f"unknown augment.renderer '{cfg.augment.renderer}'; valid: {', '.join(AUGMENT_RENDERERS)}")
        if cfg.eval.simulator not in SIMULATORS:
            raise ConfigError(f"eval.simulator={cfg.eval.simulator!r} is unknown; use one of {SIMULATORS}")
        if cfg.eval.simulator == "train" and self.spec.renderer is None:
            raise ConfigError(f"eval.simulator=train: method {cfg.method!r} renders no dataset of its own; "
                              "use eval.simulator=gt or nerf")
        physics_backend(cfg.eval.physics)  # an unknown eval.physics.backend fails here, not after training
        self._task = None
        k_task = config_key(cfg.task, cfg.seed)
        from opgen_jax.demo.user import user_demo_key

        k_demo = user_demo_key(cfg, run.root, k_task) or config_key(k_task, cfg.demo)
        gen = generator_name(cfg)
        k_gen = config_key(k_demo, gen, cfg.generator if gen else None, cfg.nerf if gen else None, cfg.mesh_resolution)
        # K is augment.num_points; the ATG stage runs with it whatever atg.num_points says
        k_atg = config_key(k_gen, cfg.sdf, self.atg_cfg().cache_key_part(), cfg.task)
        k_data = config_key(k_atg, cfg.augment.cache_key_part(), self.spec)
        # the schedule of the training and its writes (policy.group, checkpoint_every) leaves the
        # policy the same: not in the key
        k_policy = config_key(k_data if not cfg.dataset else _file_key(cfg.dataset),
                              {k: v for k, v in dataclasses.asdict(cfg.policy).items() if k not in SCHEDULE_FIELDS})
        # the paper's simulator (eval.simulator=nerf): a field fitted to the full GT scan
        scan_cfg = dataclasses.replace(cfg.generator, generator="scan")
        k_sim = config_key(k_demo, scan_cfg, cfg.nerf)
        k_eval = config_key(k_policy, cfg.eval, cfg.ggmp if not self.spec.policy else None,
                            k_sim if cfg.eval.simulator == "nerf" else None)
        self.keys = {"demo": k_demo, "generate": k_gen, "atg": k_atg, "dataset": k_data,
                     "policy": k_policy, "simfield": k_sim, "eval": k_eval}

    def atg_cfg(self):
        """The ATG options with K = `augment.num_points` (the one number of poses and samples)."""
        return dataclasses.replace(self.cfg.atg, num_points=self.cfg.augment.num_points)

    # cached artefacts ----------------------------------------------------------------------
    @property
    def task(self):
        if self._task is None:
            self._task = load_task(self.cfg)
        return self._task

    def demo(self):
        from opgen_jax.demo import load_demo
        from opgen_jax.demo.user import provide_user_demo

        if not provide_user_demo(self.cfg, self.run, self.keys["demo"], log=self.log):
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
        if self.spec.renderer is not None:  # evaluation: the dataset's images against the true object
            metrics["training"] = self.training_silhouettes(demo, res.get("radius"))
        metrics["timings"] = res.get("timings", {})
        write_json(metrics, self.run.path("generation", "metrics.json"))

    def object_center(self) -> np.ndarray:
        """The object centre as the method knows it: estimated from the demo's masks and camera
        poses (`generation.centre.demo_object_center`), never the task's or the demo's true one."""
        from opgen_jax.generation.centre import demo_object_center

        if getattr(self, "_centre", None) is None:  # the demo stage's output is fixed for this run
            self._centre = demo_object_center(self.demo())
        return self._centre.copy()

    def nerf_cfg(self, center=None):
        """The field config with its scene box around the estimated object centre (or `center`)."""
        c = self.cfg.nerf
        center = self.object_center() if center is None else center
        return dataclasses.replace(c, center=tuple(float(x) for x in np.asarray(center)))

    def mesh(self):
        import trimesh

        return trimesh.load(self.run.root / "mesh" / "object.obj", force="mesh", process=False)

    def atg(self) -> None:
        if self.spec.renderer is None:
            return
        self.generate()
        run_stage(self.run, "atg", self.keys["atg"], ["atg/trajectories.npz", "atg/stats.json"],
                  self._atg, log=self.log)

    def planning_task(self, demo, mesh=None):
        """The task as the method knows it: the generated mesh, the demo's bottleneck, skill phase
        and estimated centre (the true one with `atg.centre=truth`, which only a method reading the
        true object may set), and the task's specification (kind, start workspace); nothing else of
        the true object. `mesh` replaces the generated mesh (a diagnostic's: e.g. the true one)."""
        from opgen_jax.world.task import Skill, Task

        sl = demo.skill_slice
        # atg.centre=truth: the true centre, for the methods that read the true object only (validated)
        centre = (np.asarray(self.task.object_center, np.float64) if self.cfg.atg.centre == "truth"
                  else self.object_center())
        return Task(name=self.task.name, kind=self.task.kind, mesh=self.mesh() if mesh is None else mesh,
                    object_center=centre, bottleneck=np.asarray(demo.bottleneck_pose, np.float64),
                    skill=Skill(eef_poses=np.asarray(demo.eef_poses[sl], np.float64),
                                gripper=np.asarray(demo.gripper[sl], np.float32)),
                    workspace=self.task.workspace, bottleneck_threshold=float(demo.bottleneck_threshold))

    def plan_trajectories(self, demo, ptask, start_center=None):
        """The ATG stage's planning on `ptask`'s mesh (`planning_task`): `(Trajectories, stats)`.
        `start_center` moves the start shell off `ptask.object_center` (a diagnostic's option)."""
        from opgen_jax.atg import generate_trajectories
        from opgen_jax.collision import WarpMesh, bake_sdf

        sdf = bake_sdf(ptask.mesh, voxel_size=self.cfg.sdf.voxel_size, padding=self.cfg.sdf.padding,
                       device=self.device, sign=self.cfg.sdf.sign)
        handle = WarpMesh(ptask.mesh, device=self.device, sign=self.cfg.sdf.sign)
        return generate_trajectories(_key(self.cfg, "atg"), ptask, sdf, handle, self.atg_cfg(), demo.T_eef_cam,
                                     intrinsics=demo.intrinsics, start_center=start_center)

    def _atg(self) -> None:
        from opgen_jax.report.plots import plot_trajectories_3d

        demo = self.demo()
        ptask = self.planning_task(demo)
        trajs, stats = self.plan_trajectories(demo, ptask)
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
        """The renderer of augmented views for this method (docs/architecture.md §4).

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

            return field_renderer(nerf.load_field(self.run.root / "nerf"))
        if renderer == "gt":
            return gt_segmented_renderer(self.task.mesh, self.device)
        if renderer == "generator":
            from opgen_jax.demo import segment_object
            from opgen_jax.generation import get_generator
            from opgen_jax.generation.stage import generation_inputs, generator_task

            gcfg = dataclasses.replace(self.cfg.generator, generator=generator_name(self.cfg))
            gen = get_generator(gcfg.generator, gcfg, task=generator_task(gcfg.generator, self.task),
                                device=self.device)
            inputs = generation_inputs(demo, gcfg)[1]  # as the generation stage gives them (depth for pcd)
            key = _key(self.cfg, "render")

            def render_gen(cams):
                v = gen.generate(inputs, cams, key)
                return segment_object(np.asarray(v.images), np.asarray(v.masks))

            return render_gen
        raise ConfigError(f"unknown augment.renderer '{renderer}'; valid: {', '.join(AUGMENT_RENDERERS)}")

    def training_masks_fn(self, demo):
        """`cameras -> (N, H, W) bool`: the object masks of the images `render_fn` gives the dataset."""
        choice = self.cfg.augment.renderer
        renderer = self.spec.renderer if choice in ("field", "mesh") else choice
        if renderer == "field" and choice == "mesh":
            fn = gt_segmented_renderer(self.mesh(), self.device, with_masks=True, unlit=True)
            return lambda cams: np.asarray(fn(cams)[1])
        if renderer == "field":
            from opgen_jax import nerf

            field = nerf.load_field(self.run.root / "nerf")
            return lambda cams: np.asarray(nerf.render(field, cams)[2]) >= 0.5
        if renderer == "gt":
            fn = gt_segmented_renderer(self.task.mesh, self.device, with_masks=True)
            return lambda cams: np.asarray(fn(cams)[1])
        from opgen_jax.generation import get_generator
        from opgen_jax.generation.stage import generation_inputs, generator_task

        gcfg = dataclasses.replace(self.cfg.generator, generator=generator_name(self.cfg))
        gen = get_generator(gcfg.generator, gcfg, task=generator_task(gcfg.generator, self.task), device=self.device)
        inputs = generation_inputs(demo, gcfg)[1]
        return lambda cams: np.asarray(gen.generate(inputs, cams, _key(self.cfg, "render")).masks)

    def training_silhouettes(self, demo, radius: float | None = None) -> dict:
        """Silhouette area ratio and IoU of the dataset's images against the true object near the
        bottleneck and around it (`generation.stage.silhouette_metrics`): an evaluation measurement,
        written to generation/metrics.json and never fed back into the method."""
        from opgen_jax.generation.stage import metrics_scan, silhouette_metrics

        g = self.cfg.generator
        centre = np.asarray(self.task.object_center, np.float64)
        if radius is None:
            radius = g.radius or float(np.median(np.linalg.norm(
                np.asarray(demo.cam_poses[demo.motion_slice], np.float64)[:, 4:7] - centre, axis=1)))
        scan = metrics_scan(centre, radius, g, demo.intrinsics)
        gt = gt_segmented_renderer(self.task.mesh, self.device, with_masks=True)
        out = silhouette_metrics(self.training_masks_fn(demo), lambda cams: np.asarray(gt(cams)[1]), demo, scan,
                                 centre, g.n_azimuth_bins)
        out["renderer"] = self.cfg.augment.renderer
        return out

    def _dataset(self) -> None:
        from opgen_jax.augment.stage import build_dataset
        from opgen_jax.demo import segment_object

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
        dataset_contact_sheet(self.run, self.cfg.method, summary)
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
        # one folder (and one cached stage) per simulator: eval/ for the GT renderer, eval_nerf/
        sim = self.cfg.eval.simulator
        outputs = list(eval_paths(sim))
        run_stage(self.run, eval_folder(sim), self.keys["eval"], outputs, self._evaluate, log=self.log)
        return json.loads((self.run.root / outputs[0]).read_text())

    def sim_field(self):
        """The paper's visual simulator: a field fitted to the full ground-truth scan (~600 views
        at paper scale), cached in `sim/nerf` with its fidelity in `sim/metrics.json`."""
        from opgen_jax import nerf

        run_stage(self.run, "simfield", self.keys["simfield"], ["sim/nerf", "sim/metrics.json"],
                  self._sim_field, log=self.log)
        return nerf.load_field(self.run.root / "sim" / "nerf")

    def _sim_field(self) -> None:
        gcfg = dataclasses.replace(self.cfg.generator, generator="scan")
        fit_sim_field(self.run, self.demo(), self.task, gcfg, self.nerf_cfg(self.task.object_center), _key(self.cfg, "simfield"),
                      device=self.device, log=self.log)

    def simulator(self, demo):
        """The visual simulator named by `eval.simulator`: "gt" (warp, the true mesh), "nerf" (the
        full-scan field) or "train" (the renderer that made this run's dataset: a diagnostic)."""
        field = self.sim_field() if self.cfg.eval.simulator == "nerf" else None
        render_fn = self.render_fn(demo) if self.cfg.eval.simulator == "train" else None
        return make_simulator(self.cfg.eval.simulator, self.task, demo, self.device, field=field, render_fn=render_fn)

    def _evaluate(self) -> None:
        from opgen_jax.evaluate import evaluate_policy
        from opgen_jax.evaluate.physics import mujoco_log_file

        demo = self.demo()
        sim = self.simulator(demo)
        if self.spec.policy:
            from opgen_jax.policy import Policy

            policy = Policy.load(self.run.root / "policy")
            policy_fn = policy.act
        else:
            policy_fn = self.ggmp_policy(demo)
        # every step's pose is kept (no effect on the rollouts) for the recorded rollouts below
        ecfg = dataclasses.replace(self.cfg.eval, record_trajectory=True)
        rollouts: dict = {}
        results_path, rollouts_path = eval_paths(self.cfg.eval.simulator)
        # MuJoCo's warnings, if any, in the evaluation's folder rather than the working directory
        with mujoco_log_file(self.run.path(eval_folder(self.cfg.eval.simulator), "mujoco_log.txt")):
            res = evaluate_policy(policy_fn, self.task, ecfg, _key(self.cfg, "eval"), simulator=sim,
                                  T_eef_cam=demo.T_eef_cam, intrinsics=demo.intrinsics, rollouts=rollouts)
        # what the report's videos show, so that it needs no simulator of its own
        record_rollouts(self.run.path(rollouts_path), rollouts, sim, self.task.bottleneck)
        gen = generator_name(self.cfg)
        # generator options that change what the policy sees: opgen table gives them their own column
        hc = self.cfg.generator.hull
        options = [o for o in ("view_texture", "view_silhouette") if gen == "hull" and getattr(hc, o)]
        out = {"task": self.cfg.task.name, "method": self.cfg.method, "generator": gen,
               **({"generator_options": options} if options else {}),
               "variant": self.cfg.atg.variant, "seed": self.cfg.seed, **res,
               "timings": {**(res.get("timings") or {}), "stages": dict(self.run.timings)}}
        write_json(out, self.run.path(results_path))

    def ggmp_policy(self, demo):
        """GGMP (paper §IV): start pose by render-and-compare against the generated field, a plan
        on the generated mesh, executed open loop."""
        from opgen_jax import nerf
        from opgen_jax.baselines.ggmp import make_ggmp_policy

        g = self.cfg.ggmp
        return make_ggmp_policy(field_renderer(nerf.load_field(self.run.root / "nerf")), self.mesh(), np.asarray(demo.bottleneck_pose),
                                self.object_center(), demo.T_eef_cam, demo.intrinsics,
                                self.task.workspace, self.cfg.atg, _key(self.cfg, "ggmp"), device=self.device,
                                max_steps=self.cfg.eval.max_steps, sdf_cfg=self.cfg.sdf,
                                n_candidates=g.n_candidates, refine_iters=g.refine_iters, n_local=g.n_local,
                                n_rescale=min(g.n_rescale, g.n_candidates))
