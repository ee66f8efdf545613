# @package _global_
# Section 5.2 as literally as the paper allows: critic and action model linear in the raw state
# (and action), output clamped to +/-10 N with a straight-through gradient.
defaults:
  - override /critic: raw
  - override /actor: raw
