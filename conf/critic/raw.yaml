# The paper's literal reading: J = Wc . [x, u/F, 1].
name: raw
init_std: 0.1
cycles: 1
bellman: semi_gradient
