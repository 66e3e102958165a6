# @package _global_
# The ladder: OP-Gen as a user runs it, the RGB-only `hull` generator (nothing of the true object).
defaults:
  - override /method: op_gen
  - override /generator: hull
