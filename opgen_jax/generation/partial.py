"""`partial`: the demo frames themselves (SPARTN's source of augmented views); RGB and masks only."""

from __future__ import annotations

import jax

from opgen_jax.generation.protocol import Generator
from opgen_jax.generation.registry import register_generator
from opgen_jax.geometry import Cameras, Views

__all__ = ["make_partial"]


@register_generator("partial")
def make_partial(cfg, *, task=None, device: str | None = None) -> Generator:
    del cfg, task, device

    def generate(inputs: Views, queries: Cameras, key: jax.Array) -> Views:
        del queries, key  # nothing is imagined: the inputs are all there is
        return inputs

    return Generator("partial", generate, any_pose=False)
