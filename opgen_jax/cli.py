"""The `opgen` console script: `opgen <command> [hydra overrides]`.

Errors the user can cause (an unknown option or config name, a malformed demo, a missing mesh)
print one line and exit with status 2; anything else is a bug and keeps its traceback.

Over 400 lines: the commands, hydra's application glue (flags, sweeps, the grouped-training sweep)
and the launcher checks read best in one place, since each sweep path re-enters the same hydra app.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from opgen_jax.cli_errors import user_error_message
from opgen_jax.cli_help import HELP, table_folder, wants_help
from opgen_jax.compose import (
    CONFIG_DIR,
    canonical_overrides,
    compose_config,
    typed_config,
    with_resolved_preset,
)
from opgen_jax.errors import ConfigError
from opgen_jax.runlock import acquire_run_lock, held_run_locks, release_run_lock
from opgen_jax.validate import rewrite_overrides, validate_config
from opgen_jax.warp_init import init_warp

__all__ = ["main", "compose_config", "COMMANDS", "CONFIG_DIR"]


def _pipeline(cfg):
    from opgen_jax.pipeline import Pipeline, RunDir, resolve_run_dir

    run = RunDir(resolve_run_dir(cfg, cfg.method))
    acquire_run_lock(run.root)  # opgen_jax/runlock.py: a second process on this folder exits 2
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
            acquire_run_lock(run.root)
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

    if args and args[0] in ("-h", "--help"):
        print(COMMANDS["table"][1])
        return 0
    if not args:
        raise ConfigError("opgen table needs a folder of runs: opgen table <runs dir>")
    print(f"wrote {write_table_report(args[0])}")
    return 0


def _cmd_bench(cfg, args: list[str]) -> int:
    from opgen_jax.bench import run_bench

    stages, small, out = [], False, None
    it = iter(args)
    for a in it:
        if a in ("-h", "--help"):
            print(COMMANDS["bench"][1])
            return 0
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


# hydra's default job folder name (`override_dirname`, opgen_jax/configs/config.yaml) holds every override of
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


def _hydra_app(command: str, argv: list[str], fn=None) -> None:
    """Runs `opgen <command>` as the hydra application it is, with hydra's own command line:
    `--cfg job|hydra|all`, `--info`, `--help`, `--resolve`, `-m`, ... (hydra parses `argv`).
    Each job runs `fn(cfg)` (default: the command's own function)."""
    import logging

    import hydra
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    from opgen_jax.config import register_configs

    register_configs()
    # hydra sets up logging itself; a handler someone put on the root logger earlier (orbax's, on
    # import) would print every line twice
    logging.root.handlers.clear()

    @hydra.main(config_path=str(CONFIG_DIR), config_name="config", version_base="1.3")
    def _job(dcfg) -> None:
        hc = HydraConfig.get()
        task_overrides = list(hc.overrides.task)
        if dcfg.preset_name == "auto":
            cfg = compose_config(task_overrides)
        else:
            cfg = typed_config(dcfg)
        if cfg.run_dir is None and hc.mode == RunMode.MULTIRUN:
            cfg.run_dir = str(Path(hc.sweep.dir) / (hc.sweep.subdir or str(hc.job.num)))
        before = set(held_run_locks())
        try:
            (fn or COMMANDS[command][0])(cfg)
        finally:
            if hc.mode == RunMode.MULTIRUN:
                # a launcher's worker process (joblib's are reused) runs job after job: each job's
                # run lock ends with the job, or a later pass of the sweep on that folder, in
                # another worker, would find it held
                for key in set(held_run_locks()) - before:
                    release_run_lock(key)

    saved = sys.argv
    try:
        sys.argv = [f"opgen {command}", *argv]
        _job()
    finally:
        sys.argv = saved


# hydra's application flags (`python my_app.py --help` of any hydra application): they reach hydra.
_HYDRA_FLAGS = ("--help", "-h", "--hydra-help", "--cfg", "-c", "--package", "-p", "--resolve", "--info", "-i",
                "--run", "-r", "--shell-completion", "-sc", "--version")
_HYDRA_FLAGS_WITH_VALUE = ("--cfg", "-c", "--package", "-p", "--info", "-i")
_HYDRA_FLAGS_NO_JOB = ("--help", "-h", "--hydra-help", "--version", "--shell-completion", "-sc")


def _is_hydra_flag(arg: str) -> bool:
    return arg.split("=", 1)[0] in _HYDRA_FLAGS


def _split_flags(args: list[str]) -> tuple[list[str], list[str]]:
    """(hydra flags with their values, overrides) of a command line after the command."""
    flags, overrides, i = [], [], 0
    while i < len(args):
        a = args[i]
        if not _is_hydra_flag(a):
            overrides.append(a)
        else:
            flags.append(a)
            nxt = args[i + 1] if i + 1 < len(args) else None
            # `--cfg job`, `--info defaults`, `--package x`: a value that is no override nor flag
            if a in _HYDRA_FLAGS_WITH_VALUE and nxt is not None and "=" not in nxt and not nxt.startswith("-"):
                flags.append(nxt)
                i += 1
        i += 1
    return flags, overrides


def multirun(command: str, overrides: list[str], flags: list[str] = ()) -> int:
    """`opgen <command> -m ...`: every job's config is composed and checked first, then hydra's
    launcher (basic, joblib, submitit, ray) runs the jobs, each into its own run directory."""
    exclusive = [f for f in flags if f.split("=", 1)[0] in ("--cfg", "-c", "--info", "-i", "--run", "-r",
                                                           "--shell-completion", "-sc")]
    if exclusive:  # hydra's own rule, said in one line
        raise ConfigError(f"-m and {exclusive[0]} do not go together (hydra takes one of --run, --multirun, --cfg, "
                          "--info, --shell-completion); drop -m to see one job's config")
    jobs = expand_sweep(overrides)
    _validate_launcher(overrides)
    cfgs = [compose_config(job) for job in jobs]  # fail before any work is done
    for cfg in cfgs:
        validate_config(cfg, command)  # opgen_jax/validate.py
    if not flags:
        print(f"sweep: {len(jobs)} job(s) of `opgen {command}`")
    if not flags and command in ("train", "eval", "run") and any(c.policy.group_size() is not None for c in cfgs):
        return _grouped_multirun(command, overrides)
    _hydra_app(command, ["--multirun", *flags, *overrides, *sweep_naming(overrides)])
    return 0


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

    _hydra_app(command, ["--multirun", *pinned, *sweep_naming(pinned)], fn=prepare)
    records = [json.loads(f.read_text()) for f in sorted(manifest.glob("*.json"), key=lambda f: int(f.stem))]
    pipes = []
    for r in records:
        cfg = compose_config(r["overrides"])
        cfg.run_dir = r["run_dir"]  # as the job set it (a path with '=' needs no override quoting here)
        acquire_run_lock(r["run_dir"])  # held while this process trains the group
        pipes.append(Pipeline(cfg, RunDir(Path(r["run_dir"]))))
    try:
        Pipeline.policy_groups(pipes)
    finally:
        for r in records:  # the jobs of the next pass take them (in workers, with joblib)
            release_run_lock(r["run_dir"])
    shutil.rmtree(manifest, ignore_errors=True)
    print(f"sweep: policy.group: policies trained; `opgen {command}` per job")
    _hydra_app(command, ["--multirun", *pinned, *sweep_naming(pinned)])
    return 0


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


def hydra_flags(command: str, args: list[str]) -> int:
    """`opgen <command> --cfg job ...` and hydra's other flags (`_HYDRA_FLAGS`), as hydra has them.

    The overrides among `args` are checked first (one-line errors, exit 2), and `preset=auto` is
    resolved as a run resolves it, so that `--cfg job` prints the config the command would run.
    """
    flags, overrides = _split_flags(args)
    if not any(f in _HYDRA_FLAGS_NO_JOB for f in flags):
        overrides = with_resolved_preset(overrides)
        compose_config(overrides)
    _hydra_app(command, [*overrides, *flags])  # flags last: `--info` takes an optional value
    return 0


def _usage() -> str:
    lines = ["usage: opgen <command> [group=option] [key=value ...] [hydra flags]", "", "commands:"]
    lines += [f"  {name:9s} {help_}" for name, (_, help_) in COMMANDS.items()]
    lines += ["", "groups: task=, method=, generator=, preset=, hydra/launcher= (opgen run --help lists their options)",
              "hydra flags: --cfg job (print the composed config), --help, --info, -m (a sweep)"]
    return "\n".join(lines)


def compilation_cache() -> str | None:
    """Turns on JAX's persistent compilation cache for this process and its children.

    Every `opgen` command compiles its stages afresh (a paper-preset evaluation after the run that
    trained it compiles the renderer and the sampler again: tens of seconds of a GPU lease), and a
    sweep's jobs, an `opgen eval` in another simulator, the report tools run the same programs. A
    cached executable is the one XLA compiled, keyed by the program, the jax version and the
    device, so no number changes. Where: `$OPGEN_XLA_CACHE` (`0` turns it off), else
    `~/.cache/opgen_jax/xla`; a `JAX_COMPILATION_CACHE_DIR` the user set wins. A folder that cannot
    be made leaves the cache off (the command runs, compiling as before).

    Returns:
      The cache folder, or None where it is off.
    """
    if "JAX_COMPILATION_CACHE_DIR" in os.environ:
        return os.environ["JAX_COMPILATION_CACHE_DIR"]
    choice = os.environ.get("OPGEN_XLA_CACHE", "")
    if choice == "0":
        return None
    path = os.path.abspath(os.path.expanduser(choice or os.path.join("~", ".cache", "opgen_jax", "xla")))
    try:
        os.makedirs(path, exist_ok=True)
    except OSError:
        return None
    if not os.access(path, os.W_OK):
        return None
    os.environ["JAX_COMPILATION_CACHE_DIR"] = path  # read at jax's import, and by child processes
    if "jax" in sys.modules:  # already imported: its flag was read then
        sys.modules["jax"].config.update("jax_compilation_cache_dir", path)
    return path


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if hasattr(sys.stdout, "reconfigure"):  # stage logs line by line also when stdout is a file or a pipe
        sys.stdout.reconfigure(line_buffering=True)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(_usage())
        return 0
    command, overrides = argv[0], rewrite_overrides(argv[1:], CONFIG_DIR)  # demo=<path>, generator=<name>
    # JAX takes 75 % of a GPU's memory at its first use unless told otherwise; warp shares the card
    # with it, and jobs of a sweep (joblib launcher) may share one card, so allocate on demand
    # (measured: five paper-preset runs side by side on one H100). An explicit setting wins.
    os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")
    compilation_cache()
    try:
        if command not in COMMANDS:
            raise ConfigError(f"unknown command '{command}'; valid: {', '.join(COMMANDS)}")
        if command in HELP and wants_help(overrides):  # opgen_jax/cli_help.py
            print(HELP[command])
            return 0
        if command not in ("bench", "table"):
            overrides = canonical_overrides(overrides)
        if "-m" in overrides or "--multirun" in overrides:
            if command in ("bench", "table"):
                raise ConfigError(f"opgen {command} takes no sweep (-m)")
            flags, rest = _split_flags([o for o in overrides if o not in ("-m", "--multirun")])
            return multirun(command, rest, flags)
        if command not in ("bench", "table") and any(_is_hydra_flag(a) for a in overrides):
            return hydra_flags(command, overrides)
        if command in ("bench", "table"):
            init_warp()  # opgen_jax/warp_init.py: no banner (the pipeline commands init it in warp_device)
        if command == "bench":
            return _cmd_bench(None, overrides)
        if command == "table":
            paths = [table_folder([a for a in overrides if "=" not in a])]  # one existing folder
            cfg = compose_config([a for a in overrides if "=" in a])
            return _cmd_table(cfg, paths)
        cfg = compose_config(overrides)
        validate_config(cfg, command)  # opgen_jax/validate.py: every option, before the run folder is touched
        if command != "train":
            from opgen_jax.distributed import launch_spec

            if launch_spec() is not None:
                raise ConfigError(f"opgen {command} runs in one process; only `opgen train` spreads over several "
                                  "(unset OPGEN_COORDINATOR/..., or launch one task: srun -n 1)")
        return COMMANDS[command][0](cfg)
    except Exception as e:  # noqa: BLE001 - user_error_message keeps the traceback of anything else
        msg = user_error_message(e)  # opgen_jax/cli_errors.py: OpgenError, OSError, damaged files
        if msg is None:
            raise
        print(f"opgen: error: {msg}", file=sys.stderr)
        return 2
    finally:
        release_run_lock()


if __name__ == "__main__":
    sys.exit(main())
