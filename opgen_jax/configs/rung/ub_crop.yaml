# @package _global_
# The ladder, beside `ub`: the Upper Bound trained with diffusion_policy's random crop, 58 of 64 px
# (`policy.crop_size=58`, the project's default until 2026-12-21), evaluated on the centre crop. At the
# bottleneck the crop's +-3 px stand for 1.3-2.1 cm sideways on the six tasks
# (`python -m opgen_jax.report.crop_ambiguity --task all`; docs/stops.md, "The crop"). Reads the true
# object (as `ub`); ub minus ub_crop is what the crop costs. A different input shape: a group of its own.
defaults:
  - override /method: ub
policy:
  crop_size: 58
