# J = MLP(s/delta, u/F), one hidden tanh layer.
model:
  _target_: slvsc_torch.control.critic.MLPCritic
  hidden: 6
