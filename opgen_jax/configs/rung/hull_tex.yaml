# @package _global_
# The ladder: OP-Gen with `hull`, its views re-coloured from the input frames by viewing angle
# (generator.hull.view_texture) and the dataset rendered by the generator itself rather than by
# the field fitted to its 100 views (the paper fits the field for speed; the hull renders fast).
# RGB only: reads no truth. docs/ladder.md.
defaults:
  - override /method: op_gen
  - override /generator: hull
generator:
  hull:
    view_texture: true
augment:
  renderer: generator
