# J = Wc . [psi(z), psi(z) u/F, x~ u/F]: the RBF critic plus state-times-action terms.
name: linear_xu
centers: 9
span: 2.5
init_std: 0.1
rule: sgd
# remaining fields at their schema defaults (slvsc_torch/config.py), listed so that they can be overridden:
hidden: 6
cycles: 1
bellman: semi_gradient
rls_p0: 1.0
rls_forget: 1.0
replay: 0
replay_batch: 32
