hydra:
  run:
    dir: .
  sweep:
    dir: /tmp/t1sweep
    subdir: ${hydra.job.override_dirname}
  launcher:
    _target_: hydra._internal.core_plugins.basic_launcher.BasicLauncher
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params: null
  help:
    app_name: ${hydra.job.name}
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: '${hydra.help.header}

      == Configuration groups ==

      Compose your configuration from those groups (group=option)


      $APP_CONFIG_GROUPS


      == Config ==

      Override anything in the config (foo.bar=value)


      $CONFIG


      ${hydra.help.footer}

      '
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][HYDRA] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    loggers:
      logging_example:
        level: DEBUG
    disable_existing_loggers: false
  job_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
      file:
        class: logging.FileHandler
        formatter: simple
        filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
    root:
      level: INFO
      handlers:
      - console
      - file
    disable_existing_loggers: false
  env: {}
  mode: MULTIRUN
  searchpath: []
  callbacks: {}
  output_subdir: null
  overrides:
    hydra:
    - hydra.sweep.dir=/tmp/t1sweep
    - hydra.job.config.override_dirname.exclude_keys=['run_dir','device','hydra.launcher.n_jobs','atg.num_iters','atg.num_trajectories','augment.num_points','augment.render_batch','demo.motion_seconds','eval.max_steps','eval.n_starts','generator.metric_per_ring','generator.metric_rings','generator.n_queries','mesh_resolution','nerf.n_steps','policy.eval_every','policy.num_steps','policy.steps_per_call','preset','seed']
    - hydra.mode=MULTIRUN
    task:
    - method=no_aug,op_pcd,spartn,op_gen,ub,ggmp
    - task=drill,mug,plane,coffee_pot,bin,fryer
    - preset=smoke
    - device=cpu
    - seed=0
    - demo.motion_seconds=3.0
    - generator.n_queries=16
    - generator.metric_rings=1
    - generator.metric_per_ring=8
    - nerf.n_steps=150
    - mesh_resolution=48
    - atg.num_trajectories=4
    - atg.num_iters=40
    - augment.num_points=96
    - augment.render_batch=48
    - policy.num_steps=40
    - policy.eval_every=20
    - policy.steps_per_call=20
    - eval.n_starts=2
    - eval.max_steps=8
  job:
    name: cli
    chdir: false
    override_dirname: method=no_aug,op_pcd,spartn,op_gen,ub,ggmp,task=drill,mug,plane,coffee_pot,bin,fryer
    id: ???
    num: ???
    config_name: config
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys:
        - run_dir
        - device
        - hydra.launcher.n_jobs
        - atg.num_iters
        - atg.num_trajectories
        - augment.num_points
        - augment.render_batch
        - demo.motion_seconds
        - eval.max_steps
        - eval.n_starts
        - generator.metric_per_ring
        - generator.metric_rings
        - generator.n_queries
        - mesh_resolution
        - nerf.n_steps
        - policy.eval_every
        - policy.num_steps
        - policy.steps_per_call
        - preset
        - seed
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work/main
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /work/main/configs
      schema: file
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: ???
    choices:
      preset: smoke
      method: op_gen
      task: mug
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: basic
      hydra/output: default
  verbose: false
task:
  name: mug
  mesh: null
  scale: null
method: op_gen
demo:
  fps: 20.0
  motion_seconds: 3.0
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
  n_queries: 16
  spiral_turns: 4.0
  min_elevation_deg: 10.0
  max_elevation_deg: 75.0
  radius: null
  scan:
    n_rings: 3
    per_ring: 16
    elevation_deg:
    - 10.0
    - 75.0
  metrics_renderer: auto
  metric_rings: 1
  metric_per_ring: 8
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
    resolution: 40
    half_size: 0.15
    mask_margin_px: -0.4
    use_depth: true
    depth_margin: 0.01
    symmetry: revolve
    smooth_sigma: 0.8
    color_erode_px: 1
    visibility_tol: 2.0
    relight: true
    keep_observed: true
    keep_observed_dilate: 1
    min_shade: 0.3
    revolve_min_fraction: 1.0
    axis_search_m: 0.04
    fill_rings: true
    fill_ring_voxels: 1.0
    fill_neighbors: 32
    fill_radius_m: 0.02
  external:
    command: []
    timeout_s: 3600.0
    background_threshold: 250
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
  n_levels: 8
  n_features: 2
  log2_table_size: 14
  base_resolution: 16
  finest_resolution: 256
  hidden_dim: 32
  n_geo_features: 15
  view_dependent: false
  compute_dtype: float32
  occ_resolution: 32
  occ_march_samples: 64
  occ_alpha_threshold: 0.01
  occ_decay: 0.95
  occ_update_every: 16
  occ_warmup_steps: 64
  n_samples: 32
  sample_power: 1.0
  background:
  - 0.0
  - 0.0
  - 0.0
  batch_rays: 2048
  n_steps: 150
  steps_per_chunk: 50
  lr: 0.01
  adam_eps: 1.0e-15
  lr_decay_rate: 0.1
  lr_decay_steps: 1000
  mask_weight: 0.1
  distortion_weight: 0.1
mesh_resolution: 48
sdf:
  voxel_size: 0.01
  padding: 0.05
  sign: winding
atg:
  variant: op
  num_points: 20000
  num_trajectories: 4
  num_seeds: 4
  num_waypoints: 16
  num_iters: 40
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
  check_points: 48
augment:
  num_points: 96
  horizon: 4
  gripper_radius: 0.01
  oversample_fraction: 0.1
  render_batch: 48
  renderer: mesh
policy:
  image_size: 64
  crop_size: 58
  colour_jitter: 0.0
  resnet_width: 8
  down_dims:
  - 32
  - 64
  kernel_size: 5
  n_groups: 8
  diffusion_step_embed_dim: 32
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
  lr: 0.001
  adam_b1: 0.95
  adam_b2: 0.999
  adam_eps: 1.0e-08
  weight_decay: 1.0e-06
  warmup_steps: 20
  batch_size: 32
  num_steps: 40
  val_fraction: 0.05
  eval_every: 20
  val_max_samples: 1024
  steps_per_call: 20
  compute_dtype: float32
  num_devices: 0
eval:
  n_starts: 2
  seed: 0
  max_steps: 8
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
    hold_s: 1.0
    settle_s: 0.5
    grip_force: 40.0
    friction: 1.5
    object_density: 250.0
    trash_density: 100.0
    backend: mujoco
    threads: null
ggmp:
  n_candidates: 48
  refine_iters: 2
  n_local: 4
  n_rescale: 8
dataset: null
preset_name: smoke
run_dir: null
seed: 0
device: cpu
