"""opgen_jax: one-shot omnidirectional imitation learning with 3D generative augmentation."""

__version__ = "0.1.0"
__all__ = ["__version__"]
