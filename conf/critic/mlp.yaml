# The nonlinear option: J = f(z) + g(z) u/F with (f, g) one hidden layer of 16 tanh units on
# z = s/delta, tied to the plant's symmetry J(z, u) = J(-z, -u), hidden layer drawn with std 1;
# 3 critic steps of Eq. (16) per sampling step. docs/results.md, "The nonlinear option", measures
# each choice (MLPCritic's defaults: head joint, hidden 6, symmetric false, hidden_std null; cycles 1).
model:
  _target_: slvsc_torch.control.critic.MLPCritic
  hidden: 16
  head: action_product
  symmetric: true
  hidden_std: 1.0
cycles: 3
