# The paper's literal reading: v = Wa . [x, 1].
name: raw
output: bang_bang
gradient: tanh
init_std: 0.1
cycles: 1
explore: 0.1
