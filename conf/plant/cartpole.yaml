# The cart-pole of Section 5.1 (state theta, y, theta', y'). Its spec is the class's: force +/-10 N,
# failure limits 12 deg and 2.4 m, starts theta0 ~ U[-0.1, 0.1] rad, target band |theta| <= 0.1 rad;
# override any with +plant.input_limits=[5.0] and the like. The physical parameters are listed (at
# the class defaults) so that plant.m_c=2.0 and the like work without a '+'.
_target_: slvsc_torch.plants.CartPole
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
