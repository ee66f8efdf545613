# @package _global_
# He, Ni and Fu's (2012) goal representation HDP (slvsc_torch/learning/grhdp.py), on their protocol:
# `python scripts/train.py rule=grhdp`. Three networks of bipolar sigmoid hidden units without biases:
# reference (s = bsig(...) of [z, v]), critic on [z, s, v], action (the critic and action network are
# Si and Wang's, conf/critic/si_wang.yaml and conf/actor/si_wang.yaml, the critic one input wider for
# s). Their setup on each plant (network sizes, input scaling, starts, protocol) is
# conf/published/grhdp_PLANT.yaml. rule.* are the rule's own settings (GrHDPSettings), at their values.
defaults:
  - override /critic: si_wang
  - override /actor: si_wang
  - override /protocol: trials

rule:
  _target_: slvsc_torch.learning.grhdp.GrHDP
  alpha: 0.95
  failure_reinforcement: -1.0
  lr_initial: 0.3
  lr_drop: 0.05
  lr_every: 5
  lr_below: 0.01
  lr_floor: 0.001
  critic_cycles: 80
  critic_stop: 0.05
  actor_cycles: 100
  actor_stop: 0.005
  reference_cycles: 50
  reference_stop: 0.05
  init_range: 1.0
  reference_hidden: 6
  # Si and Wang's code's redraw of all networks when stuck (their paper does not name it): 0 = off;
  # 5 with a history of 6 and differences of 5 steps is their code's rule
  redraw_count: 0
  redraw_history: 6
  redraw_diff: 5
  output: sign  # the force F sign(v), as their cart-pole's (continuous: F v, their triple link's)
dtype: float64  # as rule=si_wang: a float32 rounding can flip a sign(v)
# up to 230 gradient steps per sampling step: compiled, the cycles are while_loops in one graph
compile: always
