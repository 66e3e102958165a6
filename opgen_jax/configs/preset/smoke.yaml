# @package _global_
# smoke: CI-sized. The whole pipeline (demo -> report) in a few minutes on a 2-core CPU.
# Expect a working run and every output file; the success rates mean nothing at this size.
preset_name: smoke
demo:
  motion_seconds: 5.0
generator:
  n_queries: 24
  scan: {n_rings: 3, per_ring: 16}
  metric_rings: 2
  metric_per_ring: 12
  hull: {resolution: 40}
nerf:
  n_levels: 8
  log2_table_size: 14
  finest_resolution: 256
  hidden_dim: 32
  occ_resolution: 32
  occ_march_samples: 64
  occ_warmup_steps: 64
  n_samples: 32
  batch_rays: 2048
  n_steps: 300
  steps_per_chunk: 50
  lr_decay_steps: 1000
mesh_resolution: 64
sdf: {voxel_size: 0.01}
atg:
  num_trajectories: 8
  num_seeds: 4
  num_waypoints: 16
  num_iters: 80
  check_points: 48
augment:
  num_points: 400
  render_batch: 200
  renderer: mesh  # the field's coloured mesh, ray cast: ~300x faster than the field on a CPU
policy:
  resnet_width: 8
  down_dims: [32, 64]
  diffusion_step_embed_dim: 32
  batch_size: 32
  num_steps: 200
  warmup_steps: 20
  lr: 0.001  # short schedules learn faster at 1e-3 (see the cpu preset)
  eval_every: 100
  steps_per_call: 50
eval:
  n_starts: 6
  max_steps: 40
  physics: {hold_s: 1.0, settle_s: 0.5}
ggmp:
  n_candidates: 48
  refine_iters: 2
  n_local: 4
  n_rescale: 8
