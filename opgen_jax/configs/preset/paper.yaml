# @package _global_
# paper: the paper's scale for one GPU (K = 20000, 100k policy steps, 100 rollouts per start set;
# the paper used 10). docs/performance.md: about 10 minutes on one H100 for demo -> report.
preset_name: paper
augment:
  num_points: 20000
policy:
  num_steps: 100000
  # the ~1.3 GB state written every 10 evaluations, not every one (policy/config.py)
  checkpoint_every: 10000
eval:
  n_starts: 100
