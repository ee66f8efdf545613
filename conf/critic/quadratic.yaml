# J = Wc . [m(x~), m(x~) u/F], m: 1, x~ and its pairwise products, x~ = (c0 x1, x2) / delta.
name: quadratic
init_std: 0.1
rule: sgd
