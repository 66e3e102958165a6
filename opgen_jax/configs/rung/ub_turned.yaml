# @package _global_
# The ladder, beside `ub`: the Upper Bound whose approaches also start turned (`atg.approach_rot_deg=15`:
# each pre-grasp, 3 cm out, is the bottleneck's orientation turned by up to 15 deg, and the straight
# approach turns back to it on the way in), so the dataset holds turned views near the goal with labels
# that turn back. The trained `ub` arrives 4-5 deg turned, where every training pose within 3 cm has the
# goal's orientation, and misses sideways the more, the more it is turned (docs/stops.md, "The trained
# Upper Bound"). Reads the true object (as `ub`); ub_turned minus ub is what the missing turned views
# cost. Same shapes as `ub`: the two train as one group.
defaults:
  - override /method: ub
atg:
  approach_rot_deg: 15.0
