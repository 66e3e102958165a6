"""Demonstrations: the Demo pytree, validation, zarr/npz I/O, bottleneck segmentation."""

from opgen_jax.demo.demo import (
    GRIPPER_RADIUS,
    SEGMENT_BACKGROUND,
    Demo,
    compose_actions,
    label_actions,
    segment_bottleneck,
    segment_object,
)
from opgen_jax.demo.io import load_demo, save_demo, validate_demo_arrays

__all__ = [
    "GRIPPER_RADIUS",
    "SEGMENT_BACKGROUND",
    "Demo",
    "compose_actions",
    "label_actions",
    "segment_bottleneck",
    "segment_object",
    "load_demo",
    "save_demo",
    "validate_demo_arrays",
]
