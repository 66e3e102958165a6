# @package _global_
# cpu: a meaningful result on a laptop CPU in about 30 minutes (K = 3000, 4k policy steps at
# reduced width, 30 rollouts per start set). Expect op_gen above no_aug on Omni starts.
preset_name: cpu
generator:
  n_queries: 100
  metric_rings: 3
  metric_per_ring: 24
nerf:
  n_levels: 12
  log2_table_size: 16
  finest_resolution: 512
  hidden_dim: 64
  occ_resolution: 64
  n_samples: 64
  batch_rays: 4096
  n_steps: 1500
  steps_per_chunk: 100
mesh_resolution: 96
sdf: {voxel_size: 0.0075}
atg:
  num_trajectories: 60
  num_seeds: 6
  num_iters: 150
augment:
  num_points: 3000
  render_batch: 500
policy:
  resnet_width: 32
  down_dims: [64, 128, 256]
  diffusion_step_embed_dim: 64
  batch_size: 64
  num_steps: 4000
  warmup_steps: 200
  eval_every: 500
eval:
  n_starts: 30
  max_steps: 150
