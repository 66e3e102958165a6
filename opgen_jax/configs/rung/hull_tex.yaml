# @package _global_
# The ladder: OP-Gen with `hull`, its views re-coloured from the input frames by viewing angle
# (generator.hull.view_texture) and the dataset rendered by the generator itself rather than by
# the field fitted to its 100 views (the paper fits the field for speed; the hull renders fast).
# The hull itself is meshed sharper (less smoothing, a tighter mask test: its near-bottleneck size
# stays within 3 % on the six tasks, its IoU near the bottleneck rises on all six; docs/geometry.md
# "A sharper hull"): with the generator rendering the dataset, its outline is the training images'.
# Its outline, near the input frames' poses, is moved to where their masks put it
# (generator.hull.view_silhouette, since 2026-12-20: the near-bottleneck gap falls as far as the
# true silhouette takes it; docs/geometry.md "The outline from the input masks").
# RGB only: reads no truth. docs/ladder.md.
defaults:
  - override /method: op_gen
  - override /generator: hull
generator:
  hull:
    view_texture: true
    view_silhouette: true
    smooth_sigma: 0.5
    mask_margin_px: -1.6
augment:
  renderer: generator
