"""Diffusion policy (paper §III-E): ResNet18-GN encoder, ConditionalUnet1D, DDPM training, DDIM inference."""

from opgen_jax.policy.config import PolicyConfig
from opgen_jax.policy.policy import Policy
from opgen_jax.policy.train import train_policy

__all__ = ["Policy", "PolicyConfig", "train_policy"]
