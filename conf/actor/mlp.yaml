# v = MLP(s/delta), one hidden tanh layer per actuator output.
model:
  _target_: slvsc_torch.control.actor.MLPActor
  hidden: 6
