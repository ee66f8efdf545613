# @package _global_
# He, Ni and Fu's GrHDP (rule=grhdp) on the triple-link inverted pendulum on a cart as they ran it: the
# plant, its voltage-driven force, starts, failure, input scaling and protocol are the ones
# conf/published/si_wang_triple_link_cartpole.yaml gives Si and Wang's rule (He, Ni and Fu ran both
# rules on one setup), with GrHDP's networks: critic 10-20-1 (the 8 states, s and v), action 8-14-1,
# reference 9-14-1 (the 8 states and v); s, in (-1, 1), unscaled.
defaults:
  - si_wang_triple_link_cartpole
  - _self_

critic:
  model:
    scale: [1.0, 0.3490658503988659, 0.3490658503988659, 0.3490658503988659, 0.625, 3.490658503988659, 3.490658503988659, 3.490658503988659, 1.0]
rule:
  reference_hidden: 14
