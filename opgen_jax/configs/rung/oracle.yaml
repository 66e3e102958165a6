# @package _global_
# The ladder: OP-Gen with oracle views (GT renders at the generator's query poses; reads the true
# object): what a perfect generator would give the rest of the method.
defaults:
  - override /method: op_gen
  - override /generator: oracle
