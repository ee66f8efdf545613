name: mlp
output: bang_bang
gradient: tanh
hidden: 6
init_std: 0.1
cycles: 1
explore: 0.1
