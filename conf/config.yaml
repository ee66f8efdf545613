# Main job: paper Section 5.2's settings (gamma, c0, tau, step sizes, 30 s of learning) with the model
# and learning choices measured in docs/results.md: RBF-linear critic (9 x 9 grid), surface action
# model (u = F sign(Wa . s/delta)), cart band delta2 = 12 instead of 24, failure cost 10, 5% action
# flips during learning, no action-model update on a failing step.
# `+experiment=paper` reads Section 5.2 literally.
# Every field is validated by slvsc_torch/config.py before any work starts.
defaults:
  - plant: cartpole
  - critic: linear
  - actor: surface
  - _self_

seed: 0
learners: 1000
device: cpu
dtype: float32
threads: 1
gamma: 0.95
learn_s: 30.0
learning: true
lr_critic: 0.03
lr_actor: 0.03
resume: null
compile: auto       # torch.compile the steps: auto (long runs) | always | never

surface:
  c0: 10.0          # the paper's k
  delta: [2.0, 12.0]   # paper: [2, 24]; see docs/results.md

failure:
  limits: [0.20943951023931956, 2.4, null, null]   # 12 deg, 2.4 m (Barto et al. 1983)
  cost: 10.0        # Bellman target of a failed step (the paper is silent)

init:
  half_width: [0.1, 0.0, 0.0, 0.0]   # theta0 ~ U[-0.1, 0.1] rad, other states 0

eval:
  episodes: 10
  episode_s: 60.0
  settle_s: 10.0
  theta_band: 0.1
  half_width: null    # same as init

log:
  every_steps: 10
  tensorboard: true
  progress: true

checkpoint:
  every_s: 10.0

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
