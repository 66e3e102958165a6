"""Compatibility re-exports of the policy trainer (`policy.trainer`), checkpoints
(`policy.checkpoint`) and training loop (`policy.loop`)."""

from opgen_jax.policy.checkpoint import CONFIG_FILE, read_saved_config, restore_checkpoint
from opgen_jax.policy.loop import train_policy
from opgen_jax.policy.trainer import (
    DeviceData,
    Trainer,
    TrainState,
    get_trainer,
    init_params,
    make_optimizer,
    split_episodes,
)

__all__ = [
    "TrainState",
    "DeviceData",
    "Trainer",
    "get_trainer",
    "init_params",
    "make_optimizer",
    "split_episodes",
    "train_policy",
    "restore_checkpoint",
    "read_saved_config",
    "CONFIG_FILE",
]
