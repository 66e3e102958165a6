# @package _global_
# GGMP: estimate the start pose against the generated geometry, plan with the ATG planner, and
# execute open loop (no policy). The geometry comes from `generator=<name>` (default hull).
method: ggmp
method_spec:
  generator: ${generator.generator}
  renderer: null
  policy: false
