# J = MLP(s/delta, u/F), one hidden tanh layer.
name: mlp
hidden: 6
init_std: 0.1
cycles: 1
bellman: semi_gradient
