# @package _global_
# Section 5.2 as literally as the paper allows: critic and action model linear in the raw state (and
# action), output clamped to +/-10 N with a straight-through gradient, delta = (2, 24), no exploration.
# The paper is silent on failures; they restart the trial with the cost 1 / (1 - gamma) = 20.
defaults:
  - override /critic: raw
  - override /actor: raw

surface:
  delta: [2.0, 24.0]
failure:
  cost: 20.0
gamma: 0.95
actor:
  explore: 0.0
  update_on_failure: true
