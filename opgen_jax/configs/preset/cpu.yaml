# @package _global_
# cpu: a first real result on a laptop CPU (K = 2000 points, 4000 policy steps at reduced width,
# 20 rollouts per start set). The dataset is rendered from the field's coloured mesh (30 dB from
# the field's own renders, ~300x faster on a CPU). Fitting the field (~10 min on 2 cores) and
# training the policy (~8 steps/s on 2 cores: ~9 min) take most of the time.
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
  num_points: 2000
  render_batch: 300
  renderer: mesh  # the field's coloured mesh, ray cast: ~300x faster than the field on a CPU
policy:
  resnet_width: 16
  down_dims: [32, 64, 128]
  diffusion_step_embed_dim: 64
  batch_size: 32
  num_steps: 4000
  warmup_steps: 100
  lr: 0.001  # 1e-4 (diffusion_policy's) learns too slowly for a 4000-step budget: val loss 0.53 vs 0.17 after 800 steps
  eval_every: 500
  steps_per_call: 50
eval:
  n_starts: 20
  max_steps: 120
