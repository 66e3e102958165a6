# opgen_jax root config. The schema (types, defaults) is opgen_jax/config.py:OpgenConfig;
# groups below set values. `opgen <command> group=name key=value ...` overrides anything here.
defaults:
  - opgen_schema
  - task: mug
  - method: op_gen
  - generator: hull
  - preset: auto
  # issue 15's ladder (ub, oracle, hull, hull_jitter, no_aug): one name sets method and generator
  - rung: null
  - _self_

# K, the number of anchored poses, is one number: augment.num_points. The ATG stage is asked for
# exactly that many (an `atg.num_points=N` on the command line is taken as augment.num_points=N).
atg:
  num_points: ${augment.num_points}
  # the approaches converge on the bottleneck from a 30-degree cone, not down one shared line, and
  # the close label turns on inside 0.7 cm, not at the first pose inside 1 cm: a policy that
  # reproduces its labels exactly then stops within the 1 cm criterion on 87 % / 73 % of the
  # mug, drill and fryer starts (Narrow / Omni) instead of 53 % / 44 % (docs/stops.md, "The
  # label ceiling"). atg.approach_cone_deg=0 augment.close_radius=null is the paper-literal rule.
  approach_cone_deg: 30.0
augment:
  close_radius: 0.007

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
  help:
    app_name: opgen
    header: |
      opgen <command> [group=name] [key=value ...] [hydra flags]: one-shot imitation learning with
      3D generative augmentation (OP-Gen). Commands: demo, generate, augment, train, eval, run,
      bench, table (`opgen --help` says what each does).
    footer: |
      Examples: opgen run preset=smoke | opgen run method=ub task=bin | opgen run generator=oracle
      Print the composed config: opgen run --cfg job [overrides]. Sweep: opgen run -m method=no_aug,op_gen
      Keys and their meaning: opgen_jax/config.py and the config classes it imports.
