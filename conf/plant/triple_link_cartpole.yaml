# @package _global_
# The triple-link inverted pendulum on a cart (slvsc_torch/plants/triple_link_cartpole.py): Eltohamy and
# Kuo's (1998) plant with the parameters He, Ni and Fu list; state (y, theta1, theta2, theta3) and their
# rates, absolute link angles from upright. Only the cart is driven: the force is bang-bang at
# +/-741.375 N (the motor's 24.7125 N/V at +/-30 V); sampling 5 ms, RK4. Failure past 1 m of the cart or
# 20 deg of any link, starts with the link angles uniform within +/-1 deg and their rates within
# +/-1 deg/s, the cart at rest; target band 0.1 rad on each link after settling, the cart unchecked.
# The surface was set once from the saturated LQR (Q = I, R = 1), not tuned: c0 = 20 is near the
# geometric mean (19.8) of its gains' position-to-velocity ratios on the three links (37, 17, 12; 20 and
# 22 at R = 1e-2 and 1e-4), and delta_i = c0 x failure_limit_i / 2 (the acrobot's rule: at rest,
# |s_i| < delta_i is within half the failure limit): 10 for the cart, 3.5 for each link (the class's
# tuned_surface).
plant:
  _target_: slvsc_torch.plants.TripleLinkCartPole
  M: 1.014
  m1: 0.4506
  m2: 0.219
  m3: 0.0568
  L1: 0.43
  L2: 0.33
  L3: 0.13
  l1: 0.37
  l2: 0.30
  l3: 0.05
  I1: 0.0042
  I2: 0.0012
  I3: 0.00010609
  g: 9.8
  cart_friction: 5.5
  joint_friction: 0.00026875
  # He, Ni and Fu's Eq. 33 Coulomb friction (cart 0.07 N, joints 0.003 N m), off here as in the class:
  # conf/published/*_triple_link_cartpole.yaml switch it on with their voltage-driven setup
  cart_coulomb: 0.0
  joint_coulomb: 0.0
  coulomb_eps: 0.05  # the smoothed sign tanh(v / coulomb_eps), m/s and rad/s
  tau: 0.005
  integrator: rk4
  substeps: 1
