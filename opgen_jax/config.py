"""The root structured config: typed dataclasses that hydra composes (configs/ holds the groups).

Library functions take the per-module dataclasses; only the CLI and the pipeline see the root.
OmegaConf validates overrides against these annotations.
"""

from __future__ import annotations

import dataclasses

from opgen_jax.world.demonstrator import DemoConfig

__all__ = ["TaskConfig", "OpgenConfig", "register_configs"]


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
class OpgenConfig:
    """Everything one run needs.

    Attributes:
      task: the task.
      demo: how the scripted demonstration is recorded.
      preset_name: the preset that set the sizes (smoke, cpu, paper; `auto` resolves to one).
      run_dir: output folder; default `runs/<task>-<method>-<timestamp>`.
      seed: master seed; every stage derives its key from it.
      device: "auto" (CUDA when present), "cpu" or "cuda".
    """

    task: TaskConfig = dataclasses.field(default_factory=TaskConfig)
    demo: DemoConfig = dataclasses.field(default_factory=DemoConfig)
    preset_name: str = "smoke"
    run_dir: str | None = None
    seed: int = 0
    device: str = "auto"


def register_configs() -> None:
    """Registers the schema with hydra's ConfigStore (idempotent)."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    cs.store(name="opgen_schema", node=OpgenConfig)
