# @package _global_
# OP-Gen (the paper's method): 3D generation from 5 demo frames -> radiance field -> ATG -> policy.
# The generator is the one chosen with `generator=<name>` (default hull; e.g. generator=external).
method: op_gen
method_spec:
  generator: ${generator.generator}
  renderer: field
  policy: true
