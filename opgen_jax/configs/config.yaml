# opgen_jax root config. The schema (types, defaults) is opgen_jax/config.py:OpgenConfig;
# groups below set values. `opgen <command> key=value ...` overrides anything here.
defaults:
  - opgen_schema
  - task: mug
  - method: op_gen
  - preset: auto
  - _self_

# Where hydra puts things: single runs write only to `run_dir`; a sweep (`opgen run -m ...`) puts
# one run directory per job under runs/sweep-<time>/<the swept overrides> (cli.sweep_naming leaves
# out the options shared by every job). No working-directory changes.
hydra:
  run:
    dir: .
  sweep:
    dir: runs/sweep-${now:%Y%m%d-%H%M%S}
    subdir: ${hydra.job.override_dirname}
  output_subdir: null
  job:
    chdir: false
    config:
      override_dirname:
        exclude_keys: [run_dir, device, hydra.launcher.n_jobs]
