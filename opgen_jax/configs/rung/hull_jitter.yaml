# @package _global_
# The ladder: OP-Gen with `hull`, trained with photometric jitter against the generated views'
# appearance (docs/results.md, "The appearance gap"). A training option: a group of its own.
defaults:
  - override /method: op_gen
  - override /generator: hull
policy:
  colour_jitter: 0.3
