# J = Wc . [psi(s/delta), psi(s/delta) u/F], psi: 9x9 Gaussian RBF grid on [-2.5, 2.5]^2 (linear in Wc).
# Learning options (cycles, bellman, rule, replay, ...) are at their schema defaults (slvsc_torch/config.py).
model:
  _target_: slvsc_torch.control.critic.RBFCritic
  centers: 9
  span: 2.5
  # inputs a rule appends to s/delta (GrHDP's sigma) that enter as psi * input, not on the grid:
  # 0 grids them too (9x more features per such input); GrHDP with 1: docs/results.md, "GrHDP"
  linear_inputs: 0
