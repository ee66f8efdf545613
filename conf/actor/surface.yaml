# v = Wa . s/delta (2 weights): u = F sign(Wa . s/delta), switching on a learned combination of surfaces.
name: surface
output: bang_bang
gradient: tanh
init_std: 0.1
cycles: 1
loss: half_square
explore: 0.05   # flip the applied force with this probability, learning only
# remaining fields at their schema defaults (slvsc_torch/config.py), listed so that they can be overridden:
centers: 7
span: 3.0
hidden: 6
update_on_failure: false   # true: also update the action model on the failing step (the paper is silent)
