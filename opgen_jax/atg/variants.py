"""The ATG variants of the paper's Table II, as data: a registry of `VariantSpec` rows.

The paper (§IV, "How would different trajectory generation pipelines affect the performance?")
ablates four implementations against OP; its words, and what each variant does here (same
starts, same planner for all but `linear`; docs/ablations.md has the long form):

- `op`, "OP": §III-C: a collision-free trajectory from the start to the bottleneck, "anchor
  points are uniformly sampled along this trajectory ... we fix its position while adjusting its
  orientation to ensure that the camera remains focused on the target object. To enhance
  generalisation, small perturbations are added to the orientation ... Finally, to ensure smooth
  rotational transitions between consecutive anchor points, the start and end points, we apply
  spherical linear interpolation (SLERP)". Here: planned path; anchors uniform in arc length;
  each anchor re-focused and perturbed by at most `atg.vrf_perturb_deg`; SLERP between the start,
  the anchors and the goal. An anchor's orientation before re-focus is the planned trajectory's
  there: the Franka Panda's as it follows the path (`atg.anchor_orientation`, default "arm"; the
  start-goal geodesic with "geodesic"). The re-focus keeps its roll about the line to the object.
- `no_vrf`, "w/o VRF": "removing the view re-focus (w/o VRF) module". The same path and anchors
  and SLERP, without re-focus and without its perturbation: an anchor keeps the orientation it
  has before re-focus, the arm's there (the start-goal geodesic with
  `atg.anchor_orientation=geodesic`), and SLERP joins them: `mp_only`'s orientations at the
  anchors, geodesic between them.
- `mp_only`, "MP only": "using only motion planning (MP only), without VRF or SLERP
  interpolation". The planner's own poses: planned positions, orientations from a Franka Panda
  whose joints move on the joint-space line from the start's configuration to the goal's while
  its TCP follows the path (`atg.arm.joint_path`); no anchors, no SLERP, no re-focus. The orientation neither faces the object nor follows
  the start-goal geodesic (a motion planner optimising joints for smoothness and collision does
  not look at the object). It differs from `no_vrf` by the SLERP between anchors only, as in
  the paper's words.
- `mp_vrf`, "MP + VRF": "applying VRF at all motion-planned trajectory points without SLERP".
  `mp_only`'s poses with every one re-focused and independently perturbed; no SLERP.
- `linear`, "Linear": "a linear variant (Linear) without collision-free planning". A straight
  line from the start to the goal with `op`'s anchors, re-focus and SLERP; no collision avoidance
  (nothing is dropped for colliding).
"""

from __future__ import annotations

from typing import NamedTuple

from opgen_jax.errors import ConfigError

__all__ = ["VariantSpec", "VARIANTS", "variant_spec", "ORIENTATION_RULES"]

ORIENTATION_RULES = ("anchors", "arm")


class VariantSpec(NamedTuple):
    """One row of the variant table (docs/ablations.md), as data.

    Attributes:
      plan: collision-free planner (else a straight line, no collision avoidance).
      orientation: "anchors" (anchors at the arm's or the geodesic's orientation,
        `ATGConfig.anchor_orientation`; SLERP between them) or "arm"
        (the Panda arm's orientation along the planned path; no anchors, no SLERP).
      refocus: view re-focus with its perturbation: of the anchors ("anchors") or of every point
        ("arm").
    """

    plan: bool
    orientation: str
    refocus: bool


VARIANTS: dict[str, VariantSpec] = {
    "op": VariantSpec(plan=True, orientation="anchors", refocus=True),
    "no_vrf": VariantSpec(plan=True, orientation="anchors", refocus=False),
    "mp_only": VariantSpec(plan=True, orientation="arm", refocus=False),
    "mp_vrf": VariantSpec(plan=True, orientation="arm", refocus=True),
    "linear": VariantSpec(plan=False, orientation="anchors", refocus=True),
}


def variant_spec(name: str) -> VariantSpec:
    """The spec of an ATG variant; an unknown name raises `ConfigError` listing the valid ones."""
    if name not in VARIANTS:
        raise ConfigError(f"atg.variant={name!r} is unknown; valid variants: {', '.join(VARIANTS)}")
    return VARIANTS[name]
