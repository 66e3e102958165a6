# opgen_jax root config. The schema (types, defaults) is opgen_jax/config.py:OpgenConfig;
# groups below set values. `opgen <command> key=value ...` overrides anything here.
defaults:
  - opgen_schema
  - task: mug
  - method: op_gen
  - preset: auto
  - _self_
