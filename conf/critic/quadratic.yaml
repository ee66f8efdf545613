# J = Wc . [m(x~), m(x~) u/F], m: 1, x~ and its pairwise products, x~ = (c0 x1, x2) / delta.
name: quadratic
init_std: 0.1
rule: sgd
# remaining fields at their schema defaults (slvsc_torch/config.py), listed so that they can be overridden:
centers: 9
span: 2.5
hidden: 6
cycles: 1
bellman: semi_gradient
rls_p0: 1.0
rls_forget: 1.0
replay: 0
replay_batch: 32
