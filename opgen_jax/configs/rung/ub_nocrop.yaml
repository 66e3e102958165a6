# @package _global_
# The ladder, beside `ub`: the Upper Bound trained without the random crop (`policy.crop_size=64`,
# the whole 64x64 image in training and evaluation). At the bottleneck the crop's +-3 px stand for
# 1.3-2.1 cm sideways on the six tasks (`python -m opgen_jax.report.crop_ambiguity --task all`,
# docs/stops.md, "The crop"): the encoder reads a sideways offset 6x less precisely through it
# (experiments/diagnostics/crop_probe.py), and a trained `ub` misses sideways. Reads the true object (as `ub`);
# ub_nocrop minus ub is what the crop costs. A different input shape: a group of its own.
defaults:
  - override /method: ub
policy:
  crop_size: 64
