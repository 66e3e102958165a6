# @package _global_
# OP-Gen (the paper's method): 3D generation from 5 demo frames -> radiance field -> ATG -> policy.
# The generator is `generator.generator` (default hull; e.g. generator.generator=external).
method: op_gen
