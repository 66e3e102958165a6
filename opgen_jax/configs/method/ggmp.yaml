# @package _global_
# GGMP: estimate the start pose against the generated geometry, plan with the ATG planner, and
# execute open loop (no policy).
method: ggmp
