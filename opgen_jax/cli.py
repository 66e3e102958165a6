"""The `opgen` console script: `opgen <command> [hydra overrides]`.

Errors the user can cause (an unknown option or config name, a malformed demo, a missing mesh)
print one line and exit with status 2; anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import sys
from pathlib import Path

from opgen_jax.errors import ConfigError, OpgenError

__all__ = ["main", "compose_config", "COMMANDS"]

CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"


def _cmd_demo(cfg) -> int:
    from opgen_jax.pipeline import RunDir, resolve_run_dir, stage_demo

    run = RunDir(resolve_run_dir(cfg, "demo"))
    run.write_config(cfg)
    demo = stage_demo(cfg, run)
    print(f"wrote {run.root / 'demo' / 'demo.zarr'} ({demo.num_frames} frames, "
          f"bottleneck at frame {demo.bottleneck_index}) and {run.root / 'demo' / 'contact_sheet.png'}")
    return 0


COMMANDS = {
    "demo": (_cmd_demo, "record a scripted demonstration: opgen demo task=mug run_dir=<dir> seed=0"),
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
    try:
        if command not in COMMANDS:
            raise ConfigError(f"unknown command '{command}'; valid: {', '.join(COMMANDS)}")
        cfg = compose_config(overrides)
        return COMMANDS[command][0](cfg)
    except OpgenError as e:
        print(f"opgen: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
