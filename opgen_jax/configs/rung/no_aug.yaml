# @package _global_
# The ladder, bottom rung: the single demonstration, no augmentation.
defaults:
  - override /method: no_aug
