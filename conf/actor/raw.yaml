# The paper's literal reading: v = Wa . [x, 1].
name: raw
output: bang_bang
gradient: tanh
init_std: 0.1
cycles: 1
explore: 0.05
# remaining fields at their schema defaults (slvsc_torch/config.py), listed so that they can be overridden:
centers: 7
span: 3.0
hidden: 6
loss: half_square
update_on_failure: false   # true: also update the action model on the failing step (the paper is silent)
