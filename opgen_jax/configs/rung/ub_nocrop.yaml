# @package _global_
# The ladder, beside `ub`: the Upper Bound trained on the whole image, without the random crop
# (`policy.crop_size=0`). Since 2026-12-21 that is the default (2026-12-21, mug, 50k steps: 65 / 72 %
# in the GT renderer against `ub` with the crop's 39 / 23 % at 100k;
# experiments/results/2026-12-21_h200_ub_turned_nocrop_mug/), so this rung now equals `ub`; it is kept
# so that the commands of that result run as written. `rung=ub_crop` is the Upper Bound with the crop.
defaults:
  - override /method: ub
policy:
  crop_size: 0
