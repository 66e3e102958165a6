# @package _global_
# A meaningful result on a laptop CPU in about 30 minutes.
preset_name: cpu
