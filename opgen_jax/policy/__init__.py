"""Diffusion policy (paper §III-E): ResNet18-GN encoder, ConditionalUnet1D, DDPM training, DDIM inference."""

from opgen_jax.policy.config import PolicyConfig
from opgen_jax.policy.group import train_group
from opgen_jax.policy.loop import train_policy
from opgen_jax.policy.policy import Policy

__all__ = ["Policy", "PolicyConfig", "train_group", "train_policy"]
