# @package hydra.launcher
# SLURM sweeps through Hydra's submitit launcher: python scripts/train.py -m hydra/launcher=slurm seed=0,1,2
# One task per job with `threads` cores; SLURM's SIGTERM at the time limit makes train.py write a
# checkpoint and exit, and resume=PATH continues it.
defaults:
  - submitit_slurm

timeout_min: 240
cpus_per_task: ${threads}
tasks_per_node: 1
nodes: 1
mem_gb: 8
gpus_per_node: null
partition: null
array_parallelism: 64
