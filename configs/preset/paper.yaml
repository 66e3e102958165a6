# @package _global_
# The paper's scale (K = 20000 points, 100k policy steps, 100 rollouts per start set); for a GPU.
preset_name: paper
