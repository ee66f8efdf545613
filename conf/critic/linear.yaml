# Deprecated: critic=linear is critic=rbf (the RBF critic, linear in its weights); kept for one release.
model:
  _target_: slvsc_torch.control.critic.LinearCritic
  centers: 9
  span: 2.5
