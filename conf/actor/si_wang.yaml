# Si and Wang's (2001) action network, 4-6-1 (ANCHORS.md, from the Si lab's MATLAB code):
# v = bsig(w2 . bsig(W1 x / scale)), bsig(q) = (1 - e^-q)/(1 + e^-q) = tanh(q/2), v in (-1, 1), no
# biases; the state scaled as the critic's (conf/critic/si_wang.yaml), in this plant's state order.
# The force is +F if v >= 0 else -F (the project's bang-bang map, their +/-10 N).
# This project's reading: the straight-through gradient of that map is the identity (gradient:
# identity), so dJ/dWa runs through v and its own bipolar sigmoid only, as their continuous action
# does; weights start N(0, actor.init_std^2).
model:
  _target_: slvsc_torch.control.actor.SiWangActor
  hidden: 6
  # null: the plant's input_scale (their cart-pole's: CartPole.input_scale), else from its spec
  # (control.surface.input_scale_from_spec: each failure limit, each rate as 0.15 s of full input gives it)
  scale: null
gradient: identity
