# J = Wc . [psi(z), psi(z) u/F, x~ u/F]: the RBF critic plus state-times-action terms.
model:
  _target_: slvsc_torch.control.critic.StateActionRBFCritic
  centers: 9
  span: 2.5
