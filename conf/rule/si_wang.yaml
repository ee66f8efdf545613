# @package _global_
# Si and Wang's (2001) direct HDP as the Si lab's MATLAB cart-pole code runs it
# (slvsc_torch/learning/si_wang.py), on their protocol: `python scripts/train.py rule=si_wang`.
# It selects their networks (critic 5-6-1, action 4-6-1: conf/critic/si_wang.yaml,
# conf/actor/si_wang.yaml) and the trials protocol; their setup on each plant is
# conf/published/si_wang_PLANT.yaml (the cart-pole's: their code's; the triple link's: He, Ni and
# Fu's). rule.* are the rule's own settings (SiWangSettings), at the code's values.
defaults:
  - override /critic: si_wang
  - override /actor: si_wang
  - override /protocol: trials

rule:
  _target_: slvsc_torch.learning.si_wang.SiWang
  alpha: 0.95
  failure_reinforcement: -1.0
  lr_initial: 0.3
  lr_drop: 0.05
  lr_every: 5
  lr_below: 0.01
  lr_floor: 0.005
  critic_cycles: 50
  critic_stop: 0.05
  actor_cycles: 100
  actor_stop: 0.005
  rescale: 1.5
  init_range: 1.0
  redraw_history: 6
  redraw_diff: 5
  redraw_count: 5
  output: sign  # the force F sign(v), their code's (continuous: F v)
dtype: float64  # their MATLAB code runs in double; a float32 rounding can flip a sign(v)
# up to 152 gradient steps per sampling step: compiled, the cycles are while_loops in one graph (a
# minute or two to compile), about 20 times the eager step's speed
compile: always
