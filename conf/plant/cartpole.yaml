# The cart-pole of Section 5.1 (state theta, y, theta', y').
name: cartpole
equations: barto     # barto (correct, default) | printed (Eq. 19 as printed) | florian
integrator: euler    # euler | semi_implicit | rk4
substeps: 1
tau: 0.02            # sampling period, s
g: 9.8
m_c: 1.0
m: 0.1
l: 0.5
mu_c: 0.0005
mu_p: 0.000002
force_mag: 10.0
