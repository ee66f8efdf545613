# v = Wa . psi(s/delta); u = +F if v >= 0 else -F, straight-through gradient of F tanh(v).
name: linear
output: bang_bang    # bang_bang | tanh
gradient: tanh       # tanh | identity
centers: 7
span: 3.0
init_std: 0.1
cycles: 1
explore: 0.05
# remaining fields at their schema defaults (slvsc_torch/config.py), listed so that they can be overridden:
hidden: 6
loss: half_square
update_on_failure: false   # true: also update the action model on the failing step (the paper is silent)
