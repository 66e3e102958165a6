"""The root structured config: typed dataclasses that hydra composes (opgen_jax/configs/ holds the groups).

Library functions take the per-module dataclasses; only the CLI and the pipeline see the root.
OmegaConf validates overrides against these annotations.
"""

from __future__ import annotations

import dataclasses
import typing

from opgen_jax.atg.config import ATGConfig
from opgen_jax.augment.config import AugmentConfig
from opgen_jax.collision.config import SDFConfig
from opgen_jax.evaluate.config import EvalConfig
from opgen_jax.generation.config import GenerationConfig
from opgen_jax.methods import MethodSpec
from opgen_jax.nerf.config import NerfConfig
from opgen_jax.policy.config import PolicyConfig
from opgen_jax.world.demonstrator import DemoConfig

__all__ = ["TaskConfig", "GGMPConfig", "OpgenConfig", "register_configs", "schema", "to_library"]


@dataclasses.dataclass
class TaskConfig:
    """Which task. `name=custom` imports `mesh` (OBJ/GLB/PLY) as a grasp task.

    Attributes:
      name: one of drill, mug, plane, coffee_pot, bin, fryer, custom.
      mesh: path of the user's mesh for `custom`.
      scale: metres per mesh unit for `custom` (default: fit the largest extent to 18 cm).
    """

    name: str = "mug"
    mesh: str | None = None
    scale: float | None = None


@dataclasses.dataclass
class GGMPConfig:
    """The GGMP baseline's render-and-compare search (opgen_jax/baselines/ggmp/).

    Attributes:
      n_candidates: coarse start-pose candidates rendered from the generated field.
      refine_iters: local random-search rounds per rollout.
      n_local: candidates per rollout and round.
      n_rescale: best coarse candidates whose radius is corrected and re-rendered.
    """

    n_candidates: int = 512
    refine_iters: int = 24
    n_local: int = 16
    n_rescale: int = 32


@dataclasses.dataclass
class OpgenConfig:
    """Everything one run needs.

    Attributes:
      task: the task.
      method: the method of the paper's Table I: no_aug, op_pcd, spartn, op_gen, ub, ggmp (the
        name; `method=<name>` also sets `method_spec` from configs/method/<name>.yaml).
      method_spec: what the method does (`opgen_jax.methods.MethodSpec`).
      demo: how the scripted demonstration is recorded.
      generator: novel views. `generator=<name>` picks the generator (opgen_jax/configs/generator/), which
        op_gen and ggmp use; the other methods fix their own.
      nerf: the radiance field fitted to the views.
      mesh_resolution: marching-cubes grid for the collision mesh.
      sdf: the signed-distance grid of that mesh.
      atg: anchored trajectory generation (`atg.variant` for Table II).
      augment: rendering and labelling (`augment.num_points` is K, the number of anchored poses
        and samples; `atg.num_points` follows it).
      policy: the diffusion policy.
      eval: closed-loop evaluation.
      ggmp: the GGMP baseline's pose search.
      dataset: train on this dataset (zarr/npz in the documented layout) instead of the run's own
        `dataset/dataset.zarr`; the stages before training are then skipped.
      demo_file: the user's own demonstration (`demo=<path>` on the command line: a .zarr folder
        or .npz file), used instead of the scripted one (opgen_jax/demo/user.py).
      preset_name: the preset that set the sizes (smoke, cpu, paper; `auto` resolves to one).
      run_dir: output folder; default `runs/<task>-<method>-<timestamp>`.
      seed: master seed; every stage derives its key from it.
      device: "auto" (CUDA when present), "cpu" or "cuda".
    """

    task: TaskConfig = dataclasses.field(default_factory=TaskConfig)
    method: str = "op_gen"
    method_spec: MethodSpec = dataclasses.field(default_factory=MethodSpec)
    demo: DemoConfig = dataclasses.field(default_factory=DemoConfig)
    generator: GenerationConfig = dataclasses.field(default_factory=GenerationConfig)
    nerf: NerfConfig = dataclasses.field(default_factory=NerfConfig)
    mesh_resolution: int = 128
    sdf: SDFConfig = dataclasses.field(default_factory=SDFConfig)
    atg: ATGConfig = dataclasses.field(default_factory=ATGConfig)
    augment: AugmentConfig = dataclasses.field(default_factory=AugmentConfig)
    policy: PolicyConfig = dataclasses.field(default_factory=PolicyConfig)
    eval: EvalConfig = dataclasses.field(default_factory=EvalConfig)
    ggmp: GGMPConfig = dataclasses.field(default_factory=GGMPConfig)
    dataset: str | None = None
    demo_file: str | None = None
    preset_name: str = "smoke"
    run_dir: str | None = None
    seed: int = 0
    device: str = "auto"


def schema():
    """The root schema as an OmegaConf node (typed, with the defaults), to merge configs onto."""
    from omegaconf import OmegaConf

    return OmegaConf.structured(_mirror(OpgenConfig))


def register_configs() -> None:
    """Registers the schema with hydra's ConfigStore (idempotent)."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    cs.store(name="opgen_schema", node=_mirror(OpgenConfig))


# --- frozen module configs under OmegaConf --------------------------------------------------
# Several module configs are frozen dataclasses because they are static (hashed) arguments of
# jitted functions. OmegaConf marks frozen dataclass nodes read-only, which would refuse every
# command-line override. So the schema handed to hydra is a mutable mirror of each config class
# (same names, types and defaults, built here once), and `to_library` turns the composed mirror
# back into the library's own classes, lists into tuples where the field is a tuple.

_MIRRORS: dict[type, type] = {}
_MIRROR_PREFIX = "_Mirror_"


def __getattr__(name: str):
    """`opgen_jax.config._Mirror_<Class>`: each mirror is reachable by its qualified name, so that
    pickle and cloudpickle (hydra's joblib launcher sends configs to its workers and back) pickle
    it by reference. Pickled by value, a dynamic dataclass comes back with its fields' `MISSING`
    as a new object, which cloudpickle then writes into the live class, and OmegaConf afterwards
    takes every field with a default factory for a missing value (seen: `opgen run -m ...
    policy.group=auto hydra/launcher=joblib` failed after its first pass)."""
    if name.startswith(_MIRROR_PREFIX):
        for cls in _config_classes(OpgenConfig):
            if cls.__name__ == name[len(_MIRROR_PREFIX):]:
                return _mirror(cls)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _config_classes(cls: type) -> list[type]:
    """`cls` and every dataclass nested in it, depth first."""
    out = [cls]
    for tp in typing.get_type_hints(cls).values():
        if dataclasses.is_dataclass(tp):
            out += [c for c in _config_classes(tp) if c not in out]
    return out


def _mirror(cls: type) -> type:
    if cls in _MIRRORS:
        return _MIRRORS[cls]
    hints = typing.get_type_hints(cls)
    fields = []
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            sub = _mirror(tp)
            fields.append((f.name, sub, dataclasses.field(default_factory=sub)))
            continue
        if f.default is not dataclasses.MISSING:
            default = dataclasses.field(default=f.default) if not isinstance(f.default, (list, dict)) else \
                dataclasses.field(default_factory=lambda v=f.default: type(v)(v))
        elif f.default_factory is not dataclasses.MISSING:
            default = dataclasses.field(default_factory=f.default_factory)
        else:
            default = dataclasses.field()
        fields.append((f.name, tp, default))
    mirror = dataclasses.make_dataclass(cls.__name__, fields)
    mirror.__doc__ = cls.__doc__
    mirror.__module__, mirror.__qualname__ = __name__, _MIRROR_PREFIX + cls.__name__  # see __getattr__
    mirror.__opgen_original__ = cls
    _MIRRORS[cls] = mirror
    return mirror


def to_library(obj):
    """Converts a composed mirror config (from `OmegaConf.to_object`) into the library's classes."""
    cls = getattr(type(obj), "__opgen_original__", None)
    if cls is None:
        return obj
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for f in dataclasses.fields(cls):
        v = to_library(getattr(obj, f.name))
        if isinstance(v, list) and typing.get_origin(hints[f.name]) is tuple:
            v = tuple(v)
        elif isinstance(v, list) and any(typing.get_origin(a) is tuple for a in typing.get_args(hints[f.name])):
            v = tuple(v)
        kwargs[f.name] = v
    return cls(**kwargs)
