# Deprecated: critic=linear_xu is critic=rbf_xu (StateActionRBFCritic); kept for one release.
model:
  _target_: slvsc_torch.control.critic.LinearXUCritic
  centers: 9
  span: 2.5
