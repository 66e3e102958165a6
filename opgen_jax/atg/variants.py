"""The ATG variants of the paper's Table II, as data: a registry of `VariantSpec` rows."""

from __future__ import annotations

from typing import NamedTuple

from opgen_jax.errors import ConfigError

__all__ = ["VariantSpec", "VARIANTS", "variant_spec"]


class VariantSpec(NamedTuple):
    """One row of the variant table (docs/ablations.md), as data.

    Attributes:
      plan: collision-free planner (else straight lines).
      orientation: "anchors", "planner" or "every_point".
      refocus: re-focus the anchors (or every point) on the object.
    """

    plan: bool
    orientation: str
    refocus: bool


VARIANTS: dict[str, VariantSpec] = {
    "op": VariantSpec(plan=True, orientation="anchors", refocus=True),
    "no_vrf": VariantSpec(plan=True, orientation="anchors", refocus=False),
    "mp_only": VariantSpec(plan=True, orientation="planner", refocus=False),
    "mp_vrf": VariantSpec(plan=True, orientation="every_point", refocus=True),
    "linear": VariantSpec(plan=False, orientation="anchors", refocus=True),
}


def variant_spec(name: str) -> VariantSpec:
    """The spec of an ATG variant; an unknown name raises `ConfigError` listing the valid ones."""
    if name not in VARIANTS:
        raise ConfigError(f"atg.variant={name!r} is unknown; valid variants: {', '.join(VARIANTS)}")
    return VARIANTS[name]
