"""Closed-loop evaluation: visual simulator, batched rollouts, start sets, physics check, statistics."""

from opgen_jax.evaluate.config import SIMULATORS, START_SETS, EvalConfig, PhysicsConfig
from opgen_jax.evaluate.evaluate import evaluate_policy, run_start_set
from opgen_jax.evaluate.metrics import summarize, wilson_interval
from opgen_jax.evaluate.physics import (
    PhysicsOutcome,
    PhysicsScene,
    ReplaySchedule,
    check_skill,
    skill_targets,
)
from opgen_jax.evaluate.rollout import (
    CollisionChecker,
    PolicyFn,
    RolloutResult,
    label_replay_policy,
    oracle_policy,
    rollout,
)
from opgen_jax.evaluate.simulator import Observation, Simulator
from opgen_jax.evaluate.starts import eval_starts, start_azimuths_deg
from opgen_jax.geometry import aim_cameras  # re-exported: the start sets' aim

__all__ = [
    "SIMULATORS",
    "START_SETS",
    "EvalConfig",
    "PhysicsConfig",
    "evaluate_policy",
    "run_start_set",
    "summarize",
    "wilson_interval",
    "PhysicsOutcome",
    "PhysicsScene",
    "ReplaySchedule",
    "check_skill",
    "skill_targets",
    "CollisionChecker",
    "PolicyFn",
    "RolloutResult",
    "label_replay_policy",
    "oracle_policy",
    "rollout",
    "Observation",
    "Simulator",
    "aim_cameras",
    "eval_starts",
    "start_azimuths_deg",
]
