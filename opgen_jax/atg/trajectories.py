"""Former home of ATG's variants, curves and generation, kept so that old imports still work.

The code lives in `atg.variants`, `atg.curves` and `atg.generate`; import from there (or from
`opgen_jax.atg`).
"""

from opgen_jax.atg.curves import TrajCurve, allocate_points, eval_curve, make_curve, resample
from opgen_jax.atg.generate import Trajectories, generate_trajectories
from opgen_jax.atg.variants import VARIANTS, VariantSpec, variant_spec

__all__ = [
    "VariantSpec",
    "VARIANTS",
    "variant_spec",
    "Trajectories",
    "TrajCurve",
    "make_curve",
    "eval_curve",
    "allocate_points",
    "resample",
    "generate_trajectories",
]
