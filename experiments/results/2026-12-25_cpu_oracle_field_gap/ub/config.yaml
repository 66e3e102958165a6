task:
  name: mug
  mesh: null
  scale: null
method: ub
method_spec:
  generator: scan
  renderer: field
  policy: true
demo:
  fps: 20.0
  motion_seconds: 7.5
  image_size: 64
  fov_deg: 70.0
  azimuth_jitter_deg: 10.0
  rotation_noise_deg: 3.0
  bow: 0.25
  wobble: 0.004
  T_eef_cam: null
generator:
  generator: hull
  n_inputs: 5
  n_queries: 100
  spiral_turns: 4.0
  min_elevation_deg: 10.0
  max_elevation_deg: 75.0
  radius: null
  scan:
    n_rings: 6
    per_ring: 100
    elevation_deg:
    - 10.0
    - 75.0
  metrics_renderer: auto
  metric_rings: 4
  metric_per_ring: 36
  n_azimuth_bins: 8
  background:
  - 1.0
  - 1.0
  - 1.0
  oracle:
    level: 0.0
    blur_sigma: 0.6
    noise_std: 6.0
    color_shift: 8.0
    jitter_deg: 1.5
    jitter_m: 0.003
  hull:
    resolution: 64
    half_size: 0.15
    mask_margin_px: -0.8
    use_depth: false
    depth_margin: 0.01
    symmetry: revolve
    smooth_sigma: 0.8
    color_erode_px: 1
    visibility_tol: 2.0
    relight: true
    keep_observed: true
    keep_observed_dilate: 2
    min_shade: 0.3
    revolve_min_fraction: 1.0
    axis_search_m: 0.04
    fill_rings: true
    fill_ring_voxels: 1.0
    fill_neighbors: 32
    fill_radius_m: 0.02
    view_texture: false
    view_sigma_deg: 10.0
    view_max_deg: 45.0
    view_erode_px: 0
    view_silhouette: false
    view_silhouette_band_px: 2
    view_silhouette_sigma_deg: 3.0
  external:
    command: []
    timeout_s: 3600.0
    background_threshold: 250
  eschernet:
    repo: ''
    checkpoint: kxic/eschernet-6dof
    python: ''
    device: ''
    resolution: 256
    focal_px: 280.0
    radius_range:
    - 1.5
    - 2.2
    fov_margin: 0.9
    data_type: auto
    guidance_scale: 3.0
    output_size: null
    background_threshold: 250
    timeout_s: 7200.0
    extra_args: []
  zero123pp:
    model: sudo-ai/zero123plus-v1.2
    custom_pipeline: sudo-ai/zero123plus-pipeline
    python: ''
    device: cuda:0
    steps: 28
    guidance_scale: 4.0
    n_runs: 1
    input_fill: 0.75
    azimuths_deg:
    - 30.0
    - 90.0
    - 150.0
    - 210.0
    - 270.0
    - 330.0
    elevations_deg:
    - 20.0
    - -10.0
    - 20.0
    - -10.0
    - 20.0
    - -10.0
    fov_deg: 30.0
    tile: 320
    background_tolerance: 6
    output_size: null
    timeout_s: 3600.0
  pcd:
    k_neighbors: 8
    std_ratio: 2.0
    splat_radius_px: 1
nerf:
  center:
  - 0.0
  - 0.0
  - 0.0
  half_size: 0.15
  n_levels: 16
  n_features: 2
  log2_table_size: 19
  base_resolution: 16
  finest_resolution: 2048
  hidden_dim: 64
  n_geo_features: 15
  view_dependent: false
  compute_dtype: float32
  occ_resolution: 64
  occ_march_samples: 128
  occ_alpha_threshold: 0.01
  occ_decay: 0.95
  occ_update_every: 16
  occ_warmup_steps: 128
  n_samples: 32
  sample_power: 1.0
  background:
  - 0.0
  - 0.0
  - 0.0
  batch_rays: 8192
  n_steps: 1000
  steps_per_chunk: 100
  lr: 0.01
  adam_eps: 1.0e-15
  lr_decay_rate: 0.1
  lr_decay_steps: 2000
  mask_weight: 0.1
  distortion_weight: 0.1
mesh_resolution: 128
sdf:
  voxel_size: 0.005
  padding: 0.05
  sign: winding
atg:
  variant: op
  num_points: 20000
  num_trajectories: 200
  num_seeds: 8
  num_waypoints: 32
  num_iters: 200
  learning_rate: 0.01
  w_vel: 1.0
  w_acc: 0.001
  w_collision: 10000.0
  w_table: 10000.0
  w_rot: 0.1
  collision_margin: 0.01
  plan_buffer: 0.01
  table_height: 0.0
  table_margin: 0.005
  goal_exempt_radius: 0.03
  approach_m: 0.03
  approach_cone_deg: 30.0
  approach_rot_deg: 0.0
  bow_max: 0.2
  num_anchors: 8
  vrf_perturb_deg: 5.0
  start_perturb_deg: 5.0
  azimuth_range_deg:
  - 0.0
  - 360.0
  radius: null
  elevation_deg: null
  reseed_rounds: 1
  check_points: 128
  arm_base: auto
  arm_base_xy:
  - 0.0
  - -0.3
  arm_base_distance: 0.4
  arm_base_azimuths_deg:
  - -90.0
  - 90.0
  - -45.0
  - 45.0
  - -135.0
  - 135.0
  - 0.0
  - 180.0
  arm_iters: 6
  arm_start_iters: 100
  arm_damping: 0.05
  centre: estimate
  anchor_orientation: arm
augment:
  num_points: 20000
  horizon: 4
  gripper_radius: 0.01
  oversample_fraction: 0.1
  close_radius: 0.007
  densify_radius: 0.0
  densify_step: 0.001
  render_batch: 4096
  renderer: field
policy:
  image_size: 64
  crop_size: 0
  colour_jitter: 0.0
  resnet_width: 64
  down_dims:
  - 256
  - 512
  - 1024
  kernel_size: 5
  n_groups: 8
  diffusion_step_embed_dim: 256
  obs_horizon: 1
  pred_horizon: 4
  action_dim: 7
  num_train_timesteps: 100
  num_inference_steps: 16
  beta_schedule: squaredcos_cap_v2
  clip_sample: true
  use_ema: true
  ema_power: 0.75
  ema_max_decay: 0.9999
  ema_min_decay: 0.0
  ema_inv_gamma: 1.0
  ema_update_after_step: 0
  lr: 0.0001
  adam_b1: 0.95
  adam_b2: 0.999
  adam_eps: 1.0e-08
  weight_decay: 1.0e-06
  warmup_steps: 500
  batch_size: 64
  num_steps: 100000
  val_fraction: 0.05
  eval_every: 1000
  checkpoint_every: 10000
  val_max_samples: 1024
  steps_per_call: 100
  compute_dtype: float32
  conv_impl: lax
  num_devices: 0
  group: 'off'
eval:
  n_starts: 100
  seed: 0
  max_steps: 300
  fps: 20.0
  success_radius: 0.01
  close_threshold: 0.5
  narrow_half_width_deg: 45.0
  start_perturb_deg: 0.0
  simulator: gt
  collision_margin: 0.001
  out_of_view_min_pixels: 8
  record_trajectory: false
  device: null
  physics:
    enabled: true
    timestep: 0.002
    hold_s: null
    settle_s: 1.5
    grip_force: 40.0
    friction: 1.5
    object_density: 250.0
    trash_density: 100.0
    backend: mujoco
    threads: null
ggmp:
  n_candidates: 512
  refine_iters: 24
  n_local: 16
  n_rescale: 32
dataset: null
demo_file: null
preset_name: paper
run_dir: /tmp/gap/ub
seed: 0
device: auto
