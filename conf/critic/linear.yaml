# J = Wc . [psi(s/delta), psi(s/delta) u/F], psi: 9x9 Gaussian RBF grid on [-2.5, 2.5]^2 (linear in Wc).
name: linear
centers: 9
span: 2.5
init_std: 0.1
cycles: 1
bellman: semi_gradient   # semi_gradient | residual
# remaining fields at their schema defaults (slvsc_torch/config.py), listed so that they can be overridden:
hidden: 6
rule: sgd
rls_p0: 1.0
rls_forget: 1.0
replay: 0
replay_batch: 32
