# J = Wc . [m(x~), m(x~) u/F], m: 1, x~ and its pairwise products, x~ = (c0 x1, x2) / delta.
model:
  _target_: slvsc_torch.control.critic.QuadraticCritic
