"""The `opgen` console script: `opgen <command> [hydra overrides]`.

Errors the user can cause (an unknown option or config name, a malformed demo, a missing mesh)
print one line and exit with status 2; anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from opgen_jax.errors import ConfigError, OpgenError

__all__ = ["main", "compose_config", "COMMANDS"]

CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"


def _pipeline(cfg):
    from opgen_jax.pipeline import Pipeline, RunDir, resolve_run_dir

    run = RunDir(resolve_run_dir(cfg, cfg.method))
    run.write_config(cfg)
    return Pipeline(cfg, run)


def _cmd_demo(cfg) -> int:
    p = _pipeline(cfg)
    demo = p.demo()
    print(f"wrote {p.run.root / 'demo' / 'demo.zarr'} ({demo.num_frames} frames, "
          f"bottleneck at frame {demo.bottleneck_index}) and {p.run.root / 'demo' / 'contact_sheet.png'}")
    return 0


def _cmd_generate(cfg) -> int:
    p = _pipeline(cfg)
    p.generate()
    print(f"wrote {p.run.root / 'generation'}, {p.run.root / 'nerf'} and {p.run.root / 'mesh' / 'object.obj'}")
    return 0


def _cmd_augment(cfg) -> int:
    p = _pipeline(cfg)
    p.dataset()
    print(f"wrote {p.run.root / 'dataset' / 'dataset.zarr'} and {p.run.root / 'atg' / 'stats.json'}")
    return 0


def _cmd_train(cfg) -> int:
    from opgen_jax.distributed import initialize_from_env, is_primary, launch_spec

    if launch_spec() is not None:  # one of several processes (Slurm, MPI, OPGEN_*): data parallel
        from opgen_jax.pipeline import Pipeline, RunDir

        if not cfg.run_dir:
            raise ConfigError("opgen train on several processes needs run_dir=<the run> (each process would "
                              "otherwise make its own timestamped folder)")
        run = RunDir(Path(cfg.run_dir))
        p = Pipeline(cfg, run)
        p.check_trainable()  # before any process waits on another
        initialize_from_env()
        if is_primary():
            run.write_config(cfg)
        p.train_processes()
        if is_primary():
            print(f"wrote {p.run.root / 'policy'}")
        return 0
    p = _pipeline(cfg)
    p.policy()
    print(f"wrote {p.run.root / 'policy'}")
    return 0


def _cmd_eval(cfg) -> int:
    p = _pipeline(cfg)
    res = p.evaluate()
    from opgen_jax.report.tables import results_table

    print(results_table([res]))
    return 0


def _cmd_run(cfg) -> int:
    import time

    from opgen_jax.report.report import write_run_report
    from opgen_jax.report.tables import results_table, timings_table

    t0 = time.perf_counter()
    p = _pipeline(cfg)
    res = p.evaluate()
    path = write_run_report(p.run.root)
    print()
    print(timings_table(p.run.timings, total=time.perf_counter() - t0))
    print()
    print(results_table([res]))
    print(f"\nreport: {path}")
    return 0


def _cmd_table(cfg, args: list[str]) -> int:
    from opgen_jax.report.report import write_table_report

    if not args:
        raise ConfigError("opgen table needs a folder of runs: opgen table <runs dir>")
    print(f"wrote {write_table_report(args[0])}")
    return 0


def _cmd_bench(cfg, args: list[str]) -> int:
    from opgen_jax.bench import run_bench

    stages, small, out = [], False, None
    it = iter(args)
    for a in it:
        if a == "--stage":
            stages.append(next(it, ""))
        elif a.startswith("--stage="):
            stages.append(a.split("=", 1)[1])
        elif a == "--small":
            small = True
        elif a.startswith("--out="):
            out = a.split("=", 1)[1]
        else:
            raise ConfigError(f"opgen bench: unknown argument '{a}' (use --stage NAME, --small, --out=FILE)")
    run_bench(stages or None, small=small, out=out)
    return 0


COMMANDS = {
    "demo": (_cmd_demo, "record a scripted demonstration: opgen demo task=mug run_dir=<dir> seed=0"),
    "generate": (_cmd_generate, "novel views, radiance field and mesh: opgen generate generator=hull run_dir=<dir>"),
    "augment": (_cmd_augment, "anchored trajectories + rendered, labelled dataset: opgen augment atg.variant=op"),
    "train": (_cmd_train, "train the diffusion policy on <run_dir>/dataset/dataset.zarr"),
    "eval": (_cmd_eval, "closed-loop Narrow/Omni evaluation: opgen eval run_dir=<dir>"),
    "run": (_cmd_run, "the whole pipeline, demo -> report: opgen run task=mug method=op_gen preset=auto"),
    "bench": (_cmd_bench, "benchmark the stages: opgen bench [--stage render|nerf|atg|policy|eval|physics] [--small]"),
    "table": (_cmd_table, "aggregate runs into the paper's tables: opgen table <runs dir>"),
}


def _has_cuda() -> bool:
    try:
        import jax

        return any(d.platform == "gpu" for d in jax.devices())
    except RuntimeError:
        return False


def compose_config(overrides: list[str]):
    """Composes configs/ + overrides into a typed `OpgenConfig`; config mistakes raise ConfigError."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from opgen_jax.config import register_configs, to_library

    if not CONFIG_DIR.is_dir():
        raise ConfigError(f"config folder not found: {CONFIG_DIR} (install from a source checkout: "
                          "pip install -e .)")
    register_configs()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
            cfg = compose(config_name="config", overrides=overrides)
            if cfg.preset_name == "auto":
                preset = "paper" if _has_cuda() else "cpu"
                cfg = compose(config_name="config", overrides=[*overrides, f"preset={preset}"])
        return to_library(OmegaConf.to_object(cfg))
    except (HydraException, OmegaConfBaseException, ValueError) as e:
        text = str(e).split("Config search path")[0]
        if e.__cause__ is not None:
            text += f": {str(e.__cause__).splitlines()[0]}"
        msg = [line.strip() for line in text.strip().splitlines() if line.strip()]
        raise ConfigError(" ".join(msg) +
                          " (see configs/ for the groups and opgen_jax/config.py for the keys)") from None


_LAUNCHER_PLUGINS = {
    "joblib": ("hydra_plugins.hydra_joblib_launcher", "hydra-joblib-launcher"),
    "submitit_slurm": ("hydra_plugins.hydra_submitit_launcher", "hydra-submitit-launcher"),
    "submitit_local": ("hydra_plugins.hydra_submitit_launcher", "hydra-submitit-launcher"),
    "ray": ("hydra_plugins.hydra_ray_launcher", "hydra-ray-launcher"),
    "cluster_slurm": ("hydra_plugins.hydra_submitit_launcher", "hydra-submitit-launcher"),
    "cluster_ray": ("hydra_plugins.hydra_ray_launcher", "hydra-ray-launcher"),
}


def expand_sweep(overrides: list[str]) -> list[list[str]]:
    """The override lists of every job of a sweep (cartesian product of `a=x,y` / `range(...)`)."""
    import itertools

    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
    except HydraException as e:
        raise ConfigError(str(e).splitlines()[0]) from None
    axes = []
    for o in parsed:
        if o.key_or_group.startswith("hydra"):
            continue
        key = ("+" if o.is_add() else "") + o.key_or_group
        values = list(o.sweep_string_iterator()) if o.is_sweep_override() else [o.get_value_element_as_str()]
        axes.append([f"{key}={v}" for v in values])
    return [list(combo) for combo in itertools.product(*axes)]


# hydra's default job folder name (`override_dirname`, configs/config.yaml) holds every override of
# the command line, which passes the file system's 255-byte limit once a sweep fixes a dozen
# options; a job's folder is named by the swept options alone, and by its number past this length.
MAX_JOB_DIRNAME = 200


def sweep_naming(overrides: list[str]) -> list[str]:
    """Hydra overrides that name each job's folder by the options the sweep varies.

    `opgen run -m method=no_aug,op_gen task=mug,bin policy.num_steps=500` gives the folders
    `method=no_aug,task=mug`, ...: the options shared by every job are left out of the names
    (they are in each run's config.yaml). Names longer than `MAX_JOB_DIRNAME` bytes fall back to
    the job number. Nothing is added where the command line sets `hydra.sweep.subdir` or the
    `override_dirname` settings itself.
    """
    from hydra.core.override_parser.overrides_parser import OverridesParser

    if any(o.startswith(("hydra.sweep.subdir", "hydra.job.config.override_dirname")) for o in overrides):
        return []
    parsed = [o for o in OverridesParser.create().parse_overrides(overrides) if not o.key_or_group.startswith("hydra")]
    fixed = sorted({o.key_or_group for o in parsed if not o.is_sweep_override()})
    swept = [o for o in parsed if o.is_sweep_override()]
    longest = sum(len(o.key_or_group) + 2 + max(len(v) for v in o.sweep_string_iterator()) for o in swept)
    if longest > MAX_JOB_DIRNAME:
        return ["hydra.sweep.subdir=${hydra.job.num}"]
    exclude = list(dict.fromkeys(["run_dir", "device", "hydra.launcher.n_jobs", *fixed]))
    return ["hydra.job.config.override_dirname.exclude_keys=[" + ",".join(f"'{k}'" for k in exclude) + "]"]


def _validate_launcher(overrides: list[str]) -> None:
    for o in overrides:
        if o.startswith("hydra/launcher="):
            name = o.split("=", 1)[1]
            if name == "basic":
                return
            if name not in _LAUNCHER_PLUGINS:
                raise ConfigError(f"unknown launcher '{name}'; valid: basic, {', '.join(_LAUNCHER_PLUGINS)}")
            module, package = _LAUNCHER_PLUGINS[name]
            import importlib.util

            if importlib.util.find_spec(module) is None:
                raise ConfigError(f"hydra/launcher={name} needs the package '{package}': "
                                  f"pip install {package} (or pip install -e '.[cluster]')")


def multirun(command: str, overrides: list[str]) -> int:
    """`opgen <command> -m ...`: every job's config is composed and checked first, then hydra's
    launcher (basic, joblib, submitit, ray) runs the jobs, each into its own run directory."""
    jobs = expand_sweep(overrides)
    _validate_launcher(overrides)
    cfgs = [compose_config(job) for job in jobs]  # fail before any work is done
    print(f"sweep: {len(jobs)} job(s) of `opgen {command}`")
    if command in ("train", "eval", "run") and any(c.policy.group_size() is not None for c in cfgs):
        return _grouped_multirun(command, overrides)
    return _launch(COMMANDS[command][0], overrides)


def _grouped_multirun(command: str, overrides: list[str]) -> int:
    """A sweep with `policy.group` (docs/grouped-training.md): the jobs' stages before training run
    as a sweep, their compatible policies train together in this process, then the sweep of
    `command` runs with every policy stage cached. Both sweeps write into one pinned sweep folder."""
    import json
    import shutil

    from opgen_jax.pipeline import Pipeline, RunDir

    sweep_dir = _sweep_dir(overrides)
    pinned = [o for o in overrides if not o.startswith("hydra.sweep.dir=")] + [f"hydra.sweep.dir={sweep_dir}"]
    manifest = Path(sweep_dir) / ".group-jobs"
    shutil.rmtree(manifest, ignore_errors=True)
    print(f"sweep: policy.group: the stages before training, per job, into {sweep_dir}")

    def prepare(cfg) -> None:
        from hydra.core.hydra_config import HydraConfig

        p = _pipeline(cfg)
        p.before_policy()
        from opgen_jax.io import write_json

        write_json({"run_dir": str(p.run.root), "overrides": list(HydraConfig.get().overrides.task)},
                   manifest / f"{HydraConfig.get().job.num}.json")

    _launch(prepare, pinned)
    records = [json.loads(f.read_text()) for f in sorted(manifest.glob("*.json"), key=lambda f: int(f.stem))]
    pipes = []
    for r in records:
        cfg = compose_config(r["overrides"])
        cfg.run_dir = r["run_dir"]  # as the job set it (a path with '=' needs no override quoting here)
        pipes.append(Pipeline(cfg, RunDir(Path(r["run_dir"]))))
    Pipeline.policy_groups(pipes)
    shutil.rmtree(manifest, ignore_errors=True)
    print(f"sweep: policy.group: policies trained; `opgen {command}` per job")
    return _launch(COMMANDS[command][0], pinned)


def _sweep_dir(overrides: list[str]) -> str:
    """The sweep folder hydra would make for these overrides (configs/config.yaml: hydra.sweep.dir)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        hcfg = compose(config_name="config", overrides=expand_sweep(overrides)[0] +
                       [o for o in overrides if o.startswith("hydra.sweep.dir=")], return_hydra_config=True)
        return str(OmegaConf.select(hcfg, "hydra.sweep.dir"))


def _launch(fn, overrides: list[str]) -> int:
    """Hydra's launcher runs `fn(cfg)` for every job of the sweep, each into its own run directory."""
    import hydra
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf

    from opgen_jax.config import register_configs, to_library

    register_configs()

    @hydra.main(config_path=str(CONFIG_DIR), config_name="config", version_base="1.3")
    def _job(dcfg) -> None:
        cfg = to_library(OmegaConf.to_object(dcfg))
        if cfg.preset_name == "auto":
            cfg = compose_config([*HydraConfig.get().overrides.task, f"preset={'paper' if _has_cuda() else 'cpu'}"])
        if cfg.run_dir is None:
            hc = HydraConfig.get()
            cfg.run_dir = str(Path(hc.sweep.dir) / (hc.sweep.subdir or str(hc.job.num)))
        fn(cfg)

    argv = sys.argv
    try:
        sys.argv = [argv[0], "--multirun", *overrides, *sweep_naming(overrides)]
        _job()
    finally:
        sys.argv = argv
    return 0


def _usage() -> str:
    lines = ["usage: opgen <command> [key=value ...]", "", "commands:"]
    lines += [f"  {name:9s} {help_}" for name, (_, help_) in COMMANDS.items()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(_usage())
        return 0
    command, overrides = argv[0], argv[1:]
    # JAX takes 75 % of a GPU's memory at its first use unless told otherwise; warp shares the card
    # with it, and jobs of a sweep (joblib launcher) may share one card, so allocate on demand
    # (measured: five paper-preset runs side by side on one H100). An explicit setting wins.
    os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")
    try:
        if command not in COMMANDS:
            raise ConfigError(f"unknown command '{command}'; valid: {', '.join(COMMANDS)}")
        if "-m" in overrides or "--multirun" in overrides:
            if command in ("bench", "table"):
                raise ConfigError(f"opgen {command} takes no sweep (-m)")
            return multirun(command, [o for o in overrides if o not in ("-m", "--multirun")])
        if command == "bench":
            return _cmd_bench(None, overrides)
        if command == "table":
            paths = [a for a in overrides if "=" not in a]
            cfg = compose_config([a for a in overrides if "=" in a])
            return _cmd_table(cfg, paths)
        cfg = compose_config(overrides)
        if command != "train":
            from opgen_jax.distributed import launch_spec

            if launch_spec() is not None:
                raise ConfigError(f"opgen {command} runs in one process; only `opgen train` spreads over several "
                                  "(unset OPGEN_COORDINATOR/..., or launch one task: srun -n 1)")
        return COMMANDS[command][0](cfg)
    except OpgenError as e:
        print(f"opgen: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
