# @package _global_
# `paper` on a machine with a CUDA GPU, `cpu` otherwise: resolved by the CLI at start.
preset_name: auto
