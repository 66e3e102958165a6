# @package _global_
# SPARTN: a partial radiance field from the demonstration's own views, augmented like OP-Gen.
method: spartn
method_spec:
  generator: partial
  renderer: field
  policy: true
