# @package _global_
# The ladder, beside `ub`: the Upper Bound whose approaches also start turned (`atg.approach_rot_deg=15`:
# each pre-grasp, 3 cm out, is the bottleneck's orientation turned by up to 15 deg, and the straight
# approach turns back to it on the way in), so the dataset holds turned views near the goal with labels
# that turn back. The trained `ub` arrives 4-5 deg turned, where every training pose within 3 cm has the
# goal's orientation, and misses sideways the more, the more it is turned (docs/stops.md, "The trained
# Upper Bound"). Reads the true object (as `ub`); ub_turned minus ub is what the missing turned views
# cost. Same shapes as `ub`: the two train as one group. Measured with the crop of then (mug, 100k,
# 2026-12-21): 37 / 35 % (GT) and 52 / 45 % (field) against `ub`'s 39 / 23 and 47 / 29: Omni only
# (experiments/results/2026-12-21_h200_ub_turned_nocrop_mug/).
defaults:
  - override /method: ub
atg:
  approach_rot_deg: 15.0
