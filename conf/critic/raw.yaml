# The paper's literal reading: J = Wc . [x, u/F, 1].
model:
  _target_: slvsc_torch.control.critic.RawLinearCritic
