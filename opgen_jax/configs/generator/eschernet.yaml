# generator=eschernet: EscherNet (Kong et al., CVPR 2024) run from your own checkout and weights,
# through opgen_jax/generation/eschernet.py (its pose, scale, intrinsics and file conventions).
# Needs generator.eschernet.repo=<EscherNet checkout> and, unless opgen's interpreter has its
# PyTorch stack, generator.eschernet.python=<its interpreter>; see docs/eschernet.md.
# Expect about a minute per 100 generated views on one GPU (EscherNet's own cost, not measured
# here); tests/generation/twins/eschernet stands in for it on a CPU in seconds.
generator: eschernet
eschernet:
  repo: ""
  checkpoint: kxic/eschernet-6dof
  python: ""
  device: ""
  resolution: 256
  focal_px: 280.0
  radius_range: [1.5, 2.2]
  fov_margin: 0.9
  data_type: auto
  guidance_scale: 3.0
  output_size: null
  background_threshold: 250
  timeout_s: 7200.0
  extra_args: []
