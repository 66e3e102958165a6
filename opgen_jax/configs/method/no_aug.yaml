# @package _global_
# No Aug: the single demonstration's motion phase only (the lower bound of Table I).
method: no_aug
method_spec:
  generator: null
  renderer: null
  policy: true
