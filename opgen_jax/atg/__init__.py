"""Anchored trajectory generation: start sampling, batched planner, anchors, VRF, SLERP, variants."""

from opgen_jax.atg.config import ATGConfig
from opgen_jax.atg.curves import allocate_points
from opgen_jax.atg.generate import Trajectories, generate_trajectories
from opgen_jax.atg.planner import PlanContext, PlanResult, plan_batch, plan_one
from opgen_jax.atg.starts import azimuth_window, sample_starts
from opgen_jax.atg.variants import VARIANTS, VariantSpec, variant_spec
from opgen_jax.atg.vrf import refocus

__all__ = [
    "ATGConfig",
    "PlanContext",
    "PlanResult",
    "plan_batch",
    "plan_one",
    "azimuth_window",
    "sample_starts",
    "VARIANTS",
    "Trajectories",
    "VariantSpec",
    "allocate_points",
    "generate_trajectories",
    "variant_spec",
    "refocus",
]
