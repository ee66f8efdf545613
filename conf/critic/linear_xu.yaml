# J = Wc . [psi(z), psi(z) u/F, x~ u/F]: the RBF critic plus state-times-action terms.
name: linear_xu
centers: 7
span: 3.0
init_std: 0.1
rule: sgd
