# @package _global_
# The ladder, above `ub`: the Upper Bound whose trajectories also use the true object centre (start
# shell, look-at, re-focus; `atg.centre=truth`) instead of the one estimated from the demo's masks,
# which lies 1-4 cm off (docs/stops.md, "The object centre"). Reads the true object; ub minus
# ub_truth is what the centre estimate costs.
defaults:
  - override /method: ub
atg:
  centre: truth
