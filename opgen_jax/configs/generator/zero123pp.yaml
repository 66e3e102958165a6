# generator=zero123pp: Zero123++ v1.2 (Shi et al. 2023) through its diffusers pipeline, run in your
# PyTorch environment by opgen_jax/generation/zero123pp_run.py; six fixed views per demo frame used
# (3 x 2 grid, azimuths relative to the frame, absolute elevations, 30-degree tiles). Needs
# generator.zero123pp.python=<its interpreter>; see docs/eschernet.md. Expect seconds per frame on
# one GPU (its README: ~5 GB VRAM); tests/generation/twins/zero123pp stands in for it on a CPU.
generator: zero123pp
zero123pp:
  model: sudo-ai/zero123plus-v1.2
  custom_pipeline: sudo-ai/zero123plus-pipeline
  python: ""
  device: cuda:0
  steps: 28
  guidance_scale: 4.0
  n_runs: 1
  input_fill: 0.75
  azimuths_deg: [30.0, 90.0, 150.0, 210.0, 270.0, 330.0]
  elevations_deg: [20.0, -10.0, 20.0, -10.0, 20.0, -10.0]
  fov_deg: 30.0
  tile: 320
  background_tolerance: 6
  output_size: null
  timeout_s: 3600.0
