"""Baseline methods beside OP-Gen (the paper's Table I): GGMP, render-and-compare pose plus plan."""

from opgen_jax.baselines.ggmp import (
    GGMPPolicy,
    camera_from_params,
    make_ggmp_policy,
    params_from_camera,
    pose_scores,
)

__all__ = ["GGMPPolicy", "make_ggmp_policy", "camera_from_params", "params_from_camera", "pose_scores"]
