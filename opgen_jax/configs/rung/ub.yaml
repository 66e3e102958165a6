# @package _global_
# The ladder of issue 15 (docs/ladder.md), top rung: the Upper Bound, a field of the full GT scan
# (reads the true object). `opgen run -m rung=ub,oracle,hull,no_aug preset=paper policy.group=auto`
defaults:
  - override /method: ub
