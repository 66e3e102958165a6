"""The methods of the paper's Table I as data: what each does with the demonstration.

A method is one config file, `opgen_jax/configs/method/<name>.yaml`, holding its name (`method`)
and its `MethodSpec` (`method_spec`); `opgen run method=<name>` selects it. A new method is a new
file there (docs/extending.md); the stages read only the spec, never the name.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from opgen_jax.errors import ConfigError

__all__ = ["MethodSpec", "AUGMENT_RENDERERS", "METHOD_RENDERERS", "method_names", "generator_name",
           "validate_method"]

# What renders the augmented views (`augment.renderer`): see `opgen_jax.stages` (render_fn).
AUGMENT_RENDERERS = ("field", "mesh", "gt", "generator")
# What a method renders its augmented views with (`method_spec.renderer`); null = no ATG.
METHOD_RENDERERS = ("field", "generator", "gt")

METHOD_DIR = Path(__file__).resolve().parent / "configs" / "method"


@dataclasses.dataclass
class MethodSpec:
    """What a method of Table I does with the demonstration (`method_spec` of the root config).

    Attributes:
      generator: the novel-view generator (a name of `opgen_jax.generation.generator_names()`),
        or None for a method without generated views. op_gen and ggmp take the one the user
        chose (`generator=<name>`: their config file says `${generator.generator}`).
      renderer: what renders the augmented views: "field" (the radiance field fitted to the
        views), "generator" (the generator itself) or "gt"; None = no anchored trajectories: the
        demonstration's own frames are the dataset.
      policy: whether a policy is trained (GGMP plans and executes open loop instead).
    """

    generator: str | None = "hull"
    renderer: str | None = "field"
    policy: bool = True


def method_names() -> tuple[str, ...]:
    """The methods `method=<name>` selects: the files of `opgen_jax/configs/method/`."""
    return tuple(sorted(p.stem for p in METHOD_DIR.glob("*.yaml")))


def validate_method(name: str, spec: MethodSpec) -> None:
    """Raises ConfigError naming what is wrong with a method's spec."""
    from opgen_jax.generation import generator_names

    if spec.generator is not None and spec.generator not in generator_names():
        raise ConfigError(f"method {name}: generator {spec.generator!r} is unknown; valid: "
                          f"{', '.join(generator_names())} (generator=<name>)")
    if spec.renderer is not None and spec.renderer not in METHOD_RENDERERS:
        raise ConfigError(f"method {name}: method_spec.renderer={spec.renderer!r}; valid: "
                          f"{', '.join(METHOD_RENDERERS)} or null")
    if spec.renderer in ("field", "generator") and spec.generator is None:
        raise ConfigError(f"method {name}: method_spec.renderer={spec.renderer} needs a generator "
                          "(method_spec.generator)")
    if not spec.policy and spec.generator is None:
        raise ConfigError(f"method {name}: a method without a policy (GGMP) plans on generated "
                          "geometry, so it needs method_spec.generator")


def generator_name(cfg) -> str | None:
    """The generator the run's method uses, or None (no generated views).

    Args:
      cfg: the root config (`opgen_jax.config.OpgenConfig`, which imports this module).
    """
    return cfg.method_spec.generator
