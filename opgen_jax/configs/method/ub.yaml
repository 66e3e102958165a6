# @package _global_
# Upper Bound: a field from a ~600-view full scan of the true object (not one-shot; a ceiling).
# Reads the true object.
method: ub
method_spec:
  generator: scan
  renderer: field
  policy: true
