# No action model: u = argmin over Omega of J(x, u), Eq. (14), scored exactly.
name: greedy
# remaining fields at their schema defaults (slvsc_torch/config.py), listed so that they can be overridden:
output: bang_bang
gradient: tanh
centers: 7
span: 3.0
hidden: 6
init_std: 0.1
cycles: 1
loss: half_square
explore: 0.05
update_on_failure: false   # true: also update the action model on the failing step (the paper is silent)
