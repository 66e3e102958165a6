# An existing Ray cluster: `opgen run -m hydra/launcher=cluster_ray ...` (set RAY_ADDRESS or
# `hydra.launcher.ray.init.address=<head>:6379`). Needs `pip install -e '.[cluster]'`.
defaults:
  - ray

ray:
  init:
    address: auto
  remote:
    num_gpus: 1
    num_cpus: 8
