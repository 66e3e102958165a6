"""Composing opgen_jax/configs/ and the command line's overrides into a typed `OpgenConfig`.

The CLI and library callers (tests, notebooks) compose configs the same way: key aliases
rewritten, `preset=auto` resolved for this machine, the method checked, hydra's errors turned
into one `ConfigError` line.
"""

from __future__ import annotations

from pathlib import Path

from opgen_jax.errors import ConfigError

__all__ = ["CONFIG_DIR", "KEY_ALIASES", "canonical_overrides", "compose_config", "typed_config", "with_resolved_preset"]

# the config groups ship inside the package (package data), so an installed opgen finds them
CONFIG_DIR = Path(__file__).resolve().parent / "configs"


def _has_cuda() -> bool:
    try:
        import jax

        return any(d.platform == "gpu" for d in jax.devices())
    except RuntimeError:
        return False


# Keys spelled two ways on the command line: the alias is rewritten to the canonical key before
# hydra sees it, so that `--cfg job`, the stage cache and the run agree. K, the number of anchored
# poses and of samples, is `augment.num_points` (config.yaml makes `atg.num_points` follow it).
KEY_ALIASES = {"atg.num_points": "augment.num_points"}


def canonical_overrides(overrides: list[str]) -> list[str]:
    """`overrides` with each alias key of `KEY_ALIASES` spelled canonically.

    Raises:
      ConfigError: an alias and its canonical key set to different values.
    """
    out, given = [], {}
    for o in overrides:
        key, eq, value = o.partition("=")
        prefix = "+" if key.startswith("+") and not key.startswith("++") else ("++" if key.startswith("++") else "")
        name = key[len(prefix):]
        if eq and name in KEY_ALIASES:
            name = KEY_ALIASES[name]
            o = f"{prefix}{name}={value}"
        if eq and name in KEY_ALIASES.values():
            if name in given and given[name] != value:
                raise ConfigError(f"{name} is given twice, as {given[name]} and {value} (atg.num_points is "
                                  f"{KEY_ALIASES.get('atg.num_points')}: one number, K); set it once")
            if name in given:
                continue
            given[name] = value
        out.append(o)
    return out


def typed_config(dcfg):
    """The composed hydra config as an `OpgenConfig`, its method checked."""
    from omegaconf import OmegaConf

    from opgen_jax.config import to_library
    from opgen_jax.methods import validate_method

    cfg = to_library(OmegaConf.to_object(dcfg))
    validate_method(cfg.method, cfg.method_spec)
    return cfg


def _config_error(e: Exception) -> ConfigError:
    text = str(e).split("Config search path")[0]
    if e.__cause__ is not None:
        text += f": {str(e.__cause__).splitlines()[0]}"
    msg = [line.strip() for line in text.strip().splitlines() if line.strip()]
    return ConfigError(" ".join(msg) + " (see opgen_jax/configs/ for the groups and opgen_jax/config.py for the keys)")


def _auto_preset() -> str:
    return "paper" if _has_cuda() else "cpu"


def compose_config(overrides: list[str]):
    """Composes opgen_jax/configs/ + overrides into a typed `OpgenConfig`.

    `preset=auto` (the default) resolves to `paper` on a machine with a CUDA GPU, else `cpu`.

    Raises:
      ConfigError: an unknown group, option or value, or an inconsistent method.
    """
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from opgen_jax.config import register_configs

    if not CONFIG_DIR.is_dir():
        raise ConfigError(f"config folder not found: {CONFIG_DIR} (a broken install: "
                          "reinstall opgen_jax, e.g. pip install --force-reinstall .)")
    from opgen_jax.validate import prepare_overrides

    overrides = prepare_overrides(canonical_overrides(overrides), CONFIG_DIR)  # demo=<path>, unknown +keys
    register_configs()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
            cfg = compose(config_name="config", overrides=overrides)
            if cfg.preset_name == "auto":
                cfg = compose(config_name="config", overrides=[*overrides, f"preset={_auto_preset()}"])
            return typed_config(cfg)
    except (HydraException, OmegaConfBaseException, ValueError) as e:
        raise _config_error(e) from None


def with_resolved_preset(overrides: list[str]) -> list[str]:
    """`overrides` plus `preset=paper|cpu` where they leave the preset `auto` (ConfigError on a
    bad override)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from opgen_jax.config import register_configs

    register_configs()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
            preset = str(compose(config_name="config", overrides=overrides).preset_name)
    except (HydraException, OmegaConfBaseException, ValueError) as e:
        raise _config_error(e) from None
    return [*overrides, f"preset={_auto_preset()}"] if preset == "auto" else overrides
