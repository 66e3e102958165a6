# @package _global_
# Upper Bound: a field from a ~600-view full scan of the true object (not one-shot; a ceiling).
method: ub
