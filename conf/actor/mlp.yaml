# The nonlinear option: v = Wa . s/delta + MLP(s/delta), one hidden layer of 6 tanh units with no
# biases, so the law is odd like the plant's and contains the surface law (conf/actor/surface.yaml).
# docs/results.md, "The nonlinear option", measures each choice (MLPActor's defaults: bias true, skip false).
model:
  _target_: slvsc_torch.control.actor.MLPActor
  hidden: 6
  bias: false
  skip: true
