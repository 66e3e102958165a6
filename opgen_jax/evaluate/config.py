"""Typed configs of the evaluation module: closed-loop rollouts, start sets and the physics check."""

from __future__ import annotations

import dataclasses
from typing import Optional

from opgen_jax.errors import ConfigError

__all__ = ["EvalConfig", "PhysicsConfig", "PHYSICS_BACKENDS", "SIMULATORS", "START_SETS", "physics_backend"]

SIMULATORS = ("gt", "nerf", "train")
START_SETS = ("narrow", "omni")
PHYSICS_BACKENDS = ("auto", "mujoco", "mjx")


@dataclasses.dataclass
class PhysicsConfig:
    """The MuJoCo replay of the skill from where the policy stopped (beyond the paper).

    Smoke-sized values: `hold_s=1.0`, `settle_s=0.5`.

    Attributes:
      enabled: run the physics check at all.
      timestep: MuJoCo step, s.
      hold_s: grasp tasks: how long the lifted object must stay up after the skill, s of sim time;
        None takes the task's `success["hold_s"]` (5 s for the built-in tasks).
      settle_s: bin/drawer: sim time after the skill before the condition is read, s.
      grip_force: largest force of each finger's position actuator, N.
      friction: sliding friction of fingers and objects (torsional and rolling follow MuJoCo defaults
        scaled down).
      object_density: density of the object's primitives, kg/m^3 (real objects are partly hollow).
      trash_density: density of the trash ball, kg/m^3 (crumpled paper).
      backend: "mujoco" (CPU MuJoCo, batched over threads with `mujoco.rollout`; the default), "mjx" (batched MJX,
        `physics.mjx.check_skill_mjx`; checked against MuJoCo on the mug on an H200: the same
        pass/fail, lifts within 0.5 mm, see tests/evaluate/test_physics_mjx.py) or "auto" (mjx when JAX's
        default backend is a GPU, else mujoco).
      threads: CPU threads of the "mujoco" backend's batched rollout (None or 0: all cores).
    """

    enabled: bool = True
    timestep: float = 0.002
    hold_s: Optional[float] = None  # noqa: UP045 - OmegaConf needs typing forms
    settle_s: float = 1.5
    grip_force: float = 40.0
    friction: float = 1.5
    object_density: float = 250.0
    trash_density: float = 100.0
    backend: str = "mujoco"
    threads: Optional[int] = None  # noqa: UP045 - OmegaConf needs typing forms


def physics_backend(cfg: PhysicsConfig) -> str:
    """The physics backend that `cfg.backend` selects: "mujoco" or "mjx".

    Raises:
      ConfigError: an unknown `eval.physics.backend`.
    """
    if cfg.backend not in PHYSICS_BACKENDS:
        raise ConfigError(f"eval.physics.backend={cfg.backend!r} is unknown; use one of {PHYSICS_BACKENDS}")
    if cfg.backend != "auto":
        return cfg.backend
    import jax

    return "mjx" if jax.default_backend() == "gpu" else "mujoco"


@dataclasses.dataclass
class EvalConfig:
    """Closed-loop evaluation in the visual simulator (paper §IV; docs/architecture.md §5).

    Paper scale: 100 starts per set (the paper used 10). Smoke-sized values: `n_starts=8`,
    `max_steps=60`, `physics.hold_s=1.0`.

    Attributes:
      n_starts: rollouts per start set (Narrow and Omni each).
      seed: seed of the start poses; fixed so that every method sees the same starts.
      max_steps: step limit of a rollout (actions at `fps`), after which it ends unsuccessful.
      fps: control rate, Hz (the paper: 20); sets the skill's timing in the physics check.
      success_radius: success iff the EEF stops within this distance of the bottleneck, m.
      close_threshold: the policy commands "close" when the gripper action exceeds this.
      narrow_half_width_deg: Narrow starts lie within ± this of the demo azimuth, Omni outside.
      start_perturb_deg: random tilt of the start orientations (0: camera exactly on the object).
      simulator: "gt" (ground-truth renderer), "nerf" (the paper's: a field fitted to the full GT
        scan; `opgen run/eval` fit and cache it in `<run>/sim/`, the library takes it as a Simulator)
        or "train" (a diagnostic, not a result: the renderer that made the policy's own dataset, so
        the policy acts in the world it was trained in; success, collisions and masks still come
        from the true object and bottleneck; docs/ladder.md).
      collision_margin: a sphere counts as colliding when it penetrates more than this, m.
      out_of_view_min_pixels: a frame is "out of view" when the object mask has fewer pixels.
      record_trajectory: keep every rollout's EEF poses (for videos).
      device: warp device for rendering and collision queries; None = best available.
      physics: the MuJoCo check.
    """

    n_starts: int = 100
    seed: int = 0
    max_steps: int = 300
    fps: float = 20.0
    success_radius: float = 0.01
    close_threshold: float = 0.5
    narrow_half_width_deg: float = 45.0
    start_perturb_deg: float = 0.0
    simulator: str = "gt"
    collision_margin: float = 0.001
    out_of_view_min_pixels: int = 8
    record_trajectory: bool = False
    device: Optional[str] = None  # noqa: UP045 - OmegaConf needs typing forms
    physics: PhysicsConfig = dataclasses.field(default_factory=PhysicsConfig)
