# SLURM through submitit: `opgen run -m hydra/launcher=cluster_slurm method=no_aug,op_gen ...`
# Needs `pip install -e '.[cluster]'`. One GPU per job; adjust partition/time to your cluster.
defaults:
  - submitit_slurm

timeout_min: 120
nodes: 1
tasks_per_node: 1
gpus_per_node: 1
cpus_per_task: 8
mem_gb: 64
partition: null
array_parallelism: 64
