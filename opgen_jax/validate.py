"""Every option checked before any stage runs: names, ranges, devices, paths and `+key=` overrides.

`check_overrides` runs on the command line before hydra composes it (an unknown key, with or
without `+`, is refused naming the closest valid one); `validate_config` runs on the composed
config before the run folder is touched, so a mistake costs seconds, not the minutes of the
stages before the one that reads the option, and never rewrites a finished run's files.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
import re
import typing
from collections.abc import Callable, Sequence
from pathlib import Path

from opgen_jax.errors import ConfigError

__all__ = ["prepare_overrides", "rewrite_overrides", "rewrite_demo_overrides", "check_overrides", "validate_config", "check_device",
           "check_run_dir", "RULES"]


# --- the command line --------------------------------------------------------------------------

def _schema_walk(root: type, path: str) -> str | None:
    """None when `path` (dotted) names an option of the dataclass `root`, else the error text."""
    cls, done = root, []
    for seg in path.split("."):
        if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
            return None  # inside a dict / list / Any option: any key is the option's own business
        names = [f.name for f in dataclasses.fields(cls)]
        where = ".".join(done) or "the root config"
        if seg not in names:
            close = difflib.get_close_matches(seg, names, n=1, cutoff=0.6)
            hint = f" (did you mean '{'.'.join([*done, close[0]])}'?)" if close else ""
            return (f"unknown key '{'.'.join([*done, seg])}'{hint}: {where} has no option '{seg}'; "
                    f"valid: {', '.join(names)}")
        tp = typing.get_type_hints(cls)[seg]
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        cls = args[0] if typing.get_origin(tp) is typing.Union and len(args) == 1 else tp
        done.append(seg)
    return None


def rewrite_demo_overrides(overrides: Sequence[str]) -> list[str]:
    """`demo=<path>` (the option a user types) -> `demo_file=<path>` (the config field).

    `demo` is also the node of the scripted recorder's options (`demo.fps=...`), which stay as
    they are; only the bare key takes a path (opgen_jax/demo/user.py).
    """
    out = []
    for o in overrides:
        key, sep, value = o.partition("=")
        if sep and key.lstrip("+") == "demo" and value and not value.startswith("{"):
            o = f"demo_file={value}"
        out.append(o)
    return out


def _groups(config_dir: str | os.PathLike) -> list[str]:
    d = Path(config_dir)
    return [p.name for p in d.iterdir() if p.is_dir()] if d.is_dir() else []


def rewrite_overrides(overrides: Sequence[str], config_dir: str | os.PathLike) -> list[str]:
    """`demo=<path>` -> `demo_file=<path>`; `generator=<name>` -> `generator.generator=<name>` where
    the config folder has no `generator/` group (where it has one, the group picks the file)."""
    out = rewrite_demo_overrides(overrides)
    if "generator" in _groups(config_dir):
        return out
    return [f"generator.generator={o.split('=', 1)[1]}"
            if o.split("=", 1)[0] == "generator" and "=" in o and not o.split("=", 1)[1].startswith("{") else o
            for o in out]


def prepare_overrides(overrides: Sequence[str], config_dir: str | os.PathLike) -> list[str]:
    """The command line as hydra should compose it: rewritten (`rewrite_overrides`), unknown keys refused.

    Args:
      overrides: `key=value` items.
      config_dir: the hydra config folder (its sub-folders are the config groups).

    Raises:
      ConfigError: an unknown key (`check_overrides`).
    """
    out = rewrite_overrides(overrides, config_dir)
    check_overrides(out, groups=_groups(config_dir))
    return out


def check_overrides(overrides: Sequence[str], *, groups: Sequence[str] = (), schema: type | None = None) -> None:
    """Refuses an override whose key is no option of the config, `+key=` and `++key=` included.

    Hydra itself lets `+polcy.lr=0.1` add a key that nothing reads (the run goes on with the
    default); here it fails like `polcy.lr=0.1`, naming the closest valid key.

    Args:
      overrides: the command line's `key=value` items.
      groups: config group names (`task`, `method`, `preset`, ...), whose overrides pick a file.
      schema: the root dataclass (default `OpgenConfig`).

    Raises:
      ConfigError: an unknown key.
    """
    if schema is None:
        from opgen_jax.config import OpgenConfig

        schema = OpgenConfig
    for item in overrides:
        if item.startswith("~") or "=" not in item:
            continue  # deletions and flags are hydra's to judge
        key = item.split("=", 1)[0].lstrip("+")
        if not key or key.startswith("hydra") or "/" in key or "@" in key or key in groups:
            continue
        err = _schema_walk(schema, key)
        if err:
            raise ConfigError(f"{item}: {err} (see opgen_jax/config.py for the keys)")


# --- the composed config -----------------------------------------------------------------------

def _get(cfg, path: str):
    obj = cfg
    for seg in path.split("."):
        obj = getattr(obj, seg)
    return obj


def _positive(v) -> bool:
    return v is not None and v > 0


def _non_negative(v) -> bool:
    return v is not None and v >= 0


def _unit(v) -> bool:  # [0, 1)
    return 0 <= v < 1


def _pair(lo_min: float, hi_max: float, *, strict: bool = False) -> Callable:
    def ok(v) -> bool:
        if v is None:
            return True
        if len(v) != 2:
            return False
        lo, hi = float(v[0]), float(v[1])
        return lo_min <= lo and hi <= hi_max and (lo < hi if strict else lo <= hi)

    return ok


_POS, _NONNEG = (_positive, "must be > 0"), (_non_negative, "must be >= 0")

# (dotted key, test, what a valid value is). Options checked by their own config class
# (`PolicyConfig.validate`, `NerfConfig.validate`, `GenerationConfig.validate`) are not repeated.
RULES: list[tuple[str, Callable, str]] = [
    ("seed", _non_negative, "must be >= 0 (a JAX PRNG seed)"),
    ("mesh_resolution", lambda v: 8 <= v <= 1024, "must be in [8, 1024] (marching-cubes cells per axis)"),
    ("demo.fps", *_POS), ("demo.motion_seconds", *_POS),
    ("demo.image_size", lambda v: 8 <= v <= 2048, "must be in [8, 2048] pixels"),
    ("demo.fov_deg", lambda v: 0 < v < 180, "must be in (0, 180) degrees"),
    ("demo.azimuth_jitter_deg", *_NONNEG), ("demo.rotation_noise_deg", *_NONNEG),
    ("demo.bow", *_NONNEG), ("demo.wobble", *_NONNEG),
    ("demo.T_eef_cam", lambda v: v is None or len(v) == 7, "must be 7 numbers (wxyz_xyz) or null"),
    ("generator.spiral_turns", *_POS),
    ("generator.scan.n_rings", *_POS), ("generator.scan.per_ring", *_POS),
    ("generator.scan.elevation_deg", _pair(-90, 90), "must be (low, high) degrees in [-90, 90], low <= high"),
    ("generator.metric_rings", *_POS), ("generator.metric_per_ring", *_POS),
    ("generator.external.timeout_s", *_POS),
    ("generator.pcd.k_neighbors", *_POS), ("generator.pcd.std_ratio", *_POS),
    ("generator.pcd.splat_radius_px", *_NONNEG),
    ("nerf.lr", *_POS), ("nerf.adam_eps", *_POS),
    ("nerf.lr_decay_rate", lambda v: 0 < v <= 1, "must be in (0, 1]"),
    ("nerf.lr_decay_steps", *_POS), ("nerf.mask_weight", *_NONNEG), ("nerf.distortion_weight", *_NONNEG),
    ("nerf.occ_warmup_steps", *_NONNEG),
    ("sdf.voxel_size", lambda v: 0 < v <= 0.1, "must be in (0, 0.1] metres"),
    ("sdf.padding", *_NONNEG),
    # atg.num_points is augment.num_points (K), checked there
    ("atg.num_trajectories", *_POS), ("atg.num_seeds", *_POS),
    ("atg.num_waypoints", lambda v: v >= 2, "must be >= 2 (the endpoints)"),
    ("atg.num_iters", *_NONNEG), ("atg.learning_rate", *_POS),
    ("atg.w_vel", *_NONNEG), ("atg.w_acc", *_NONNEG), ("atg.w_collision", *_NONNEG),
    ("atg.w_table", *_NONNEG), ("atg.w_rot", *_NONNEG),
    ("atg.collision_margin", *_NONNEG), ("atg.plan_buffer", *_NONNEG), ("atg.table_margin", *_NONNEG),
    ("atg.goal_exempt_radius", *_NONNEG), ("atg.approach_m", *_NONNEG), ("atg.bow_max", *_NONNEG),
    ("atg.approach_cone_deg", lambda v: 0 <= v < 90, "must be in [0, 90) degrees"),
    ("atg.approach_rot_deg", lambda v: 0 <= v <= 180, "must be in [0, 180] degrees"),
    ("atg.num_anchors", *_NONNEG), ("atg.vrf_perturb_deg", *_NONNEG), ("atg.start_perturb_deg", *_NONNEG),
    ("atg.azimuth_range_deg", _pair(-360, 720, strict=True), "must be (low, high) degrees with low < high"),
    ("atg.radius", lambda v: v is None or (len(v) == 2 and 0 < v[0] <= v[1]),
     "must be (low, high) metres with 0 < low <= high, or null"),
    ("atg.elevation_deg", _pair(-90, 90), "must be (low, high) degrees in [-90, 90], low <= high, or null"),
    ("atg.reseed_rounds", *_NONNEG), ("atg.check_points", lambda v: v >= 2, "must be >= 2"),
    ("atg.arm_base_distance", *_POS),
    ("atg.arm_base_azimuths_deg", lambda v: len(v) >= 1, "must list at least one azimuth (degrees)"),
    ("atg.arm_iters", *_NONNEG), ("atg.arm_start_iters", *_NONNEG), ("atg.arm_damping", *_POS),
    ("augment.num_points", *_POS), ("augment.horizon", *_POS), ("augment.gripper_radius", *_POS),
    ("augment.oversample_fraction", _unit, "must be in [0, 1)"), ("augment.render_batch", *_POS),
    ("augment.close_radius", lambda v: v is None or v > 0, "must be > 0 metres, or null (= augment.gripper_radius)"),
    ("augment.densify_radius", *_NONNEG), ("augment.densify_step", *_POS),
    ("policy.lr", *_POS), ("policy.adam_eps", *_POS),
    ("policy.adam_b1", _unit, "must be in [0, 1)"), ("policy.adam_b2", _unit, "must be in [0, 1)"),
    ("policy.weight_decay", *_NONNEG), ("policy.warmup_steps", *_NONNEG),
    ("policy.image_size", lambda v: 8 <= v <= 1024, "must be in [8, 1024] pixels"),
    ("policy.kernel_size", *_POS), ("policy.n_groups", *_POS), ("policy.diffusion_step_embed_dim", *_POS),
    ("policy.pred_horizon", *_POS), ("policy.num_train_timesteps", *_POS),
    ("policy.ema_max_decay", lambda v: 0 <= v <= 1, "must be in [0, 1]"),
    ("policy.ema_min_decay", lambda v: 0 <= v <= 1, "must be in [0, 1]"),
    ("policy.ema_update_after_step", *_NONNEG),
    ("eval.n_starts", *_POS), ("eval.max_steps", *_POS), ("eval.fps", *_POS),
    ("eval.success_radius", *_POS), ("eval.narrow_half_width_deg", lambda v: 0 < v < 180, "must be in (0, 180)"),
    ("eval.start_perturb_deg", *_NONNEG), ("eval.collision_margin", *_NONNEG),
    ("eval.out_of_view_min_pixels", *_NONNEG),
    ("eval.physics.timestep", lambda v: 0 < v <= 0.05, "must be in (0, 0.05] s"),
    ("eval.physics.hold_s", lambda v: v is None or v >= 0, "must be >= 0 s or null"),
    ("eval.physics.settle_s", *_NONNEG), ("eval.physics.grip_force", *_POS), ("eval.physics.friction", *_POS),
    ("eval.physics.object_density", *_POS), ("eval.physics.trash_density", *_POS),
    ("eval.physics.threads", lambda v: v is None or v >= 0, "must be >= 0 (0 or null: all cores)"),
    ("ggmp.n_candidates", *_POS), ("ggmp.refine_iters", *_NONNEG), ("ggmp.n_local", *_POS),
    ("ggmp.n_rescale", *_POS),
]


def _non_finite(obj, prefix: str = ""):
    """The first float option (dotted key, value) that is NaN or infinite, or None."""
    if dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            hit = _non_finite(v, f"{prefix}{f.name}." if dataclasses.is_dataclass(v) else f"{prefix}{f.name}")
            if hit:
                return hit
        return None
    if isinstance(obj, float) and not math.isfinite(obj):
        return prefix, obj
    if isinstance(obj, (list, tuple)):
        for v in obj:
            if isinstance(v, float) and not math.isfinite(v):
                return prefix, obj
    return None


def _choice(key: str, value, valid: Sequence[str], *, wording: str = "{key}={value!r} is unknown") -> None:
    if value not in valid:
        close = difflib.get_close_matches(str(value), list(valid), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ConfigError(wording.format(key=key, value=value) + f"{hint}; valid: {', '.join(valid)}")


_DEVICE = re.compile(r"cuda(?::(\d+))?")


def check_device(value: str | None, key: str = "device", *, allow_none: bool = False) -> None:
    """Refuses a device name that is not auto/cpu/cuda/cuda:<n>, or a CUDA device this host lacks.

    Raises:
      ConfigError: naming `key`, the value and what to use instead.
    """
    if value is None and allow_none:
        return
    if value in ("auto", "cpu"):
        return
    m = _DEVICE.fullmatch(str(value))
    if not m:
        raise ConfigError(f"{key}={value!r} is not a device; valid: auto, cpu, cuda, cuda:<index>")
    from opgen_jax.warp_init import cuda_device_count

    n, idx = cuda_device_count(), int(m.group(1) or 0)
    if n == 0:
        raise ConfigError(f"{key}={value}: this machine has no usable CUDA GPU (no NVIDIA driver or card found); "
                          f"use {key}=cpu, or {key}=auto to take a GPU where there is one")
    if idx >= n:
        raise ConfigError(f"{key}={value}: this machine has {n} CUDA device(s), cuda:0..cuda:{n - 1}")


def _check_path(key: str, value: str | None, *, what: str) -> None:
    if value is None or value == "":
        return
    p = Path(os.path.expanduser(str(value)))
    if not p.exists():
        raise ConfigError(f"{key}={value}: no such file or folder ({what})")


def check_run_dir(value: str | None) -> None:
    """Refuses a `run_dir` that is a file, lies under a file, or cannot be written.

    Raises:
      ConfigError: naming the path and the reason.
    """
    if not value:
        return
    p = Path(os.path.expanduser(str(value)))
    if p.exists() and not p.is_dir():
        raise ConfigError(f"run_dir={value}: is a file, not a folder; give run_dir= a folder path")
    probe = p
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise ConfigError(f"run_dir={value}: {probe} is a file, so no folder can be made under it; "
                          "give run_dir= a folder path")
    if probe.exists() and not os.access(probe, os.W_OK | os.X_OK):
        raise ConfigError(f"run_dir={value}: {probe} is not writable (read-only or no permission); "
                          "give a run_dir= on a writable disk")


# the commands whose stages reach the policy (it sees the demo's camera images)
_POLICY_COMMANDS = ("train", "eval", "run")


def validate_config(cfg, command: str | None = None) -> None:
    """Checks every option of a composed `OpgenConfig`; the first problem raises ConfigError.

    Names (method, task, atg variant, generator, renderers, simulator, physics backend), value
    ranges (`RULES`, plus each module config's own `validate`), finite floats, the device (one
    that exists here), and the files named by `dataset=`, `demo=` and `task.mesh=` (a user demo
    is validated with `load_demo`; a custom mesh is loaded and checked).

    Args:
      cfg: the composed config.
      command: the `opgen` command it is for (None: all stages); the demo's image size must
        equal `policy.image_size` only where the policy is trained or run.

    Raises:
      ConfigError, DemoError, AssetError: naming the key, the value and what is valid.
    """
    from opgen_jax.atg import VARIANTS
    from opgen_jax.atg.config import ANCHOR_ORIENTATIONS, ARM_BASES
    from opgen_jax.evaluate.config import PHYSICS_BACKENDS, SIMULATORS
    from opgen_jax.generation.registry import generator_names
    from opgen_jax.methods import AUGMENT_RENDERERS, method_names
    from opgen_jax.world.tasks import TASK_NAMES

    hit = _non_finite(cfg)
    if hit:
        raise ConfigError(f"{hit[0]}={hit[1]!r}: must be a finite number")
    _choice("method", cfg.method, list(method_names()))
    _choice("task", cfg.task.name, [*TASK_NAMES, "custom"])
    _choice("atg.variant", cfg.atg.variant, list(VARIANTS))
    _choice("atg.centre", cfg.atg.centre, ["estimate", "truth"])
    _choice("atg.anchor_orientation", cfg.atg.anchor_orientation, list(ANCHOR_ORIENTATIONS))
    _choice("atg.arm_base", cfg.atg.arm_base, list(ARM_BASES))
    if cfg.atg.centre == "truth":
        from opgen_jax.generation.stage import READS_TRUTH

        if cfg.method_spec.generator not in READS_TRUTH:
            raise ConfigError(f"atg.centre=truth reads the true object's centre, which method={cfg.method} "
                              f"(generator {cfg.method_spec.generator}) does not have; only methods whose generator "
                              f"reads the true object ({', '.join(READS_TRUTH)}: method=ub, or generator=oracle) "
                              "may set it; leave atg.centre=estimate")
    _choice("generator.generator", cfg.generator.generator, list(generator_names()))
    _choice("augment.renderer", cfg.augment.renderer, list(AUGMENT_RENDERERS),
            wording="unknown {key} {value!r}")  # the pipeline's own wording, kept
    _choice("eval.simulator", cfg.eval.simulator, list(SIMULATORS))
    _choice("eval.physics.backend", cfg.eval.physics.backend, list(PHYSICS_BACKENDS))
    _choice("sdf.sign", cfg.sdf.sign, ["winding", "normal"])
    for key, ok, why in RULES:
        v = _get(cfg, key)
        try:
            good = bool(ok(v))
        except (TypeError, ValueError):
            good = False
        if not good:
            raise ConfigError(f"{key}={v!r}: {why}")
    if cfg.task.scale is not None and not cfg.task.scale > 0:
        raise ConfigError(f"task.scale={cfg.task.scale!r}: must be > 0 (metres per mesh unit)")
    cfg.generator.validate()
    cfg.nerf.validate()
    cfg.policy.validate()
    check_run_dir(cfg.run_dir)
    check_device(cfg.device, "device")
    check_device(cfg.eval.device, "eval.device", allow_none=True)
    _check_path("dataset", cfg.dataset, what="a dataset .zarr folder or .npz file")
    demo_file = getattr(cfg, "demo_file", None)
    policy_stage = command is None or command in _POLICY_COMMANDS
    if demo_file:
        _check_path("demo", demo_file, what="a demonstration .zarr folder or .npz file")
        from opgen_jax.demo import load_demo

        size = load_demo(demo_file).images.shape[1:3]  # DemoError naming the field
        if tuple(size) != (cfg.policy.image_size,) * 2 and not cfg.dataset and policy_stage:
            raise ConfigError(f"demo={demo_file} has {size[1]}x{size[0]} images but policy.image_size="
                              f"{cfg.policy.image_size}: the policy sees the demo's camera; set "
                              f"policy.image_size={size[0]} (and policy.crop_size, if you crop, at most that), or record square "
                              f"images of {cfg.policy.image_size} px")
    elif cfg.demo.image_size != cfg.policy.image_size and not cfg.dataset and policy_stage:
        raise ConfigError(f"demo.image_size={cfg.demo.image_size} but policy.image_size={cfg.policy.image_size}: "
                          "the policy sees the demo's camera, set both to the same size")
    from opgen_jax.demo.user import check_user_demo

    check_user_demo(cfg)  # a run folder's user demo is never replaced
    if cfg.task.mesh and cfg.task.name != "custom":
        raise ConfigError(f"task.mesh={cfg.task.mesh} is only read with task=custom, not task={cfg.task.name}")
    if cfg.task.name == "custom":
        from opgen_jax.rundir import load_task

        load_task(cfg)  # AssetError / ConfigError naming the mesh problem (opgen_jax/world/mesh_check.py)
