# The paper's literal reading: J = Wc . [x, u/F, 1].
name: raw
init_std: 0.1
cycles: 1
bellman: semi_gradient
# remaining fields at their schema defaults (slvsc_torch/config.py), listed so that they can be overridden:
centers: 9
span: 2.5
hidden: 6
rule: sgd
rls_p0: 1.0
rls_forget: 1.0
replay: 0
replay_batch: 32
