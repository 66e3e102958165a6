# @package _global_
# cpu: a first real result on a laptop CPU (K = 800 points, 1500 policy steps at reduced width,
# 20 rollouts per start set). On the busy 2-core dev machine (2026-12-13) the 3D generation took
# ~10 min and rendering 1200 points ~28 min (1.4 s per image): plan on about an hour on 2 cores.
# The radiance field's CPU rendering (~1e4 rays/s) and policy training dominate the time.
preset_name: cpu
generator:
  n_queries: 100
  metric_rings: 2
  metric_per_ring: 18
nerf:
  n_levels: 12
  log2_table_size: 15
  finest_resolution: 512
  hidden_dim: 32
  occ_resolution: 48
  n_samples: 32
  batch_rays: 2048
  n_steps: 800
  steps_per_chunk: 50
mesh_resolution: 80
sdf: {voxel_size: 0.0075}
atg:
  num_trajectories: 40
  num_seeds: 4
  num_waypoints: 24
  num_iters: 120
augment:
  num_points: 800
  render_batch: 300
policy:
  resnet_width: 16
  down_dims: [32, 64, 128]
  diffusion_step_embed_dim: 64
  batch_size: 32
  num_steps: 1500
  warmup_steps: 100
  eval_every: 250
  steps_per_call: 50
eval:
  n_starts: 20
  max_steps: 120
