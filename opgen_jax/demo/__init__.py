"""Demonstrations: the Demo pytree, validation, zarr/npz I/O, bottleneck segmentation."""

from opgen_jax.demo.demo import (
    GRIPPER_RADIUS,
    Demo,
    compose_actions,
    label_actions,
    segment_bottleneck,
)
from opgen_jax.demo.io import load_demo, save_demo, validate_demo_arrays

__all__ = [
    "GRIPPER_RADIUS",
    "Demo",
    "compose_actions",
    "label_actions",
    "segment_bottleneck",
    "load_demo",
    "save_demo",
    "validate_demo_arrays",
]
