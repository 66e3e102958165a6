"""User-caused errors: one clear message naming the field, file or option, and how to fix it."""

from __future__ import annotations

__all__ = [
    "OpgenError",
    "ConfigError",
    "DemoError",
    "DatasetError",
    "AssetError",
    "GeneratorError",
    "CheckpointError",
]


class OpgenError(Exception):
    """Base of every error a user can cause. The CLI prints the message alone and exits 2."""


class ConfigError(OpgenError):
    """An unknown option, a misspelt key, a wrong type or an out-of-range value in a config."""


class DemoError(OpgenError):
    """A malformed demonstration: missing key, wrong shape or dtype, NaN pose, ..."""


class DatasetError(OpgenError):
    """A malformed augmented dataset (missing keys, wrong shapes)."""


class AssetError(OpgenError):
    """A missing, empty or unreadable mesh or texture file."""


class GeneratorError(OpgenError):
    """A novel-view generator failed (missing command, non-zero exit, wrong outputs)."""


class CheckpointError(OpgenError):
    """A checkpoint is missing or was written by an incompatible config."""
