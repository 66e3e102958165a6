# @package _global_
# CI-sized: the whole pipeline in minutes on a 2-core laptop CPU. Results are not meaningful.
preset_name: smoke
demo:
  motion_seconds: 5.0
