# Si and Wang's (2001) critic network, 5-6-1 (ANCHORS.md, from the Si lab's MATLAB code):
# J = w2 . bsig(W1 [x / scale, u/F]), bsig(q) = (1 - e^-q)/(1 + e^-q) = tanh(q/2), linear output,
# no biases (their equations have none). The state is divided component-wise by their
# [12 deg, 120 deg/s, 2.4 m, 1.5 m/s], written here in this plant's state order (theta, y, theta', y'),
# angles in radians.
# This project's reading: the critic sees u/F of the force applied (+/-1, the bang-bang map), where
# their network sees the action network's output; weights start N(0, critic.init_std^2).
# The cycles and thresholds of their inner loop are set by +experiment=si_wang, not here.
model:
  _target_: slvsc_torch.control.critic.SiWangCritic
  hidden: 6
  scale: [0.20943951023931956, 2.4, 2.0943951023931953, 1.5]  # 12 deg, 2.4 m, 120 deg/s, 1.5 m/s
