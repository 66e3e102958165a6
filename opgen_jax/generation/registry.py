"""The generators' registry: each backend registers its factory by name; lookups list the valid names."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import TYPE_CHECKING

from opgen_jax.errors import ConfigError

if TYPE_CHECKING:  # the registry only stores factories; it never needs the protocol's types at run time
    from opgen_jax.generation.protocol import Generator

__all__ = ["BUILTIN_BACKENDS", "register_generator", "get_generator", "generator_names"]

# The built-in backends, by module. They are imported by name on the first lookup, so this module
# imports none of them (each imports this one to register itself): no import circle, and
# `import opgen_jax.generation.registry` stays light. A plugin registers itself the same way
# (`@register_generator("mine")`) once its module is imported.
BUILTIN_BACKENDS: tuple[str, ...] = (
    "opgen_jax.generation.oracle",
    "opgen_jax.generation.scan",
    "opgen_jax.generation.hull",
    "opgen_jax.generation.external",
    "opgen_jax.generation.partial",
    "opgen_jax.generation.pcd",
    "opgen_jax.generation.eschernet",
    "opgen_jax.generation.zero123pp",
)

Factory = Callable[..., "Generator"]
_REGISTRY: dict[str, Factory] = {}
_loaded = False


def register_generator(name: str) -> Callable[[Factory], Factory]:
    """Decorator: registers `factory(cfg: GenerationConfig, *, task, device) -> Generator` as `name`.

    Raises:
      ValueError: `name` is already taken by another factory.
    """

    def deco(factory: Factory) -> Factory:
        old = _REGISTRY.get(name)
        if old is not None and getattr(old, "__qualname__", None) != getattr(factory, "__qualname__", None):
            raise ValueError(f"generator name {name!r} is already registered by {old.__module__}.{old.__qualname__}")
        _REGISTRY[name] = factory
        return factory

    return deco


def _load_builtins() -> None:
    global _loaded
    if not _loaded:
        for module in BUILTIN_BACKENDS:
            importlib.import_module(module)
        _loaded = True


def generator_names() -> tuple[str, ...]:
    """The registered generator names, sorted."""
    _load_builtins()
    return tuple(sorted(_REGISTRY))


def get_generator(name: str, cfg, *, task=None, device: str | None = None) -> Generator:
    """The generator `name` built from its config.

    Args:
      name: one of `generator_names()`.
      cfg: the `GenerationConfig` (each backend reads its own sub-config).
      task: the `Task`; required only by the generators that see the true object (oracle, scan).
      device: warp device of the renderers ("cpu", "cuda:0"), default the best available.

    Raises:
      ConfigError: unknown name (the message lists the valid ones), or a missing requirement.
    """
    _load_builtins()
    if name not in _REGISTRY:
        raise ConfigError(f"unknown generator {name!r}; valid generators: {', '.join(sorted(_REGISTRY))}")
    return _REGISTRY[name](cfg, task=task, device=device)
