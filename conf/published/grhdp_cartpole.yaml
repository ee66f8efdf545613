# @package _global_
# He, Ni and Fu's GrHDP (rule=grhdp) on the cart-pole as their paper gives it: the Barto cart-pole with
# friction, +/-10 N bang-bang (F sign(v)), RK4 at 0.02 s; every trial starts with theta uniform in
# +/-0.1 deg and theta' in +/-0.5 deg/s, the cart at rest; success is one trial of 6000 steps (Si and
# Wang's criteria, "the same" in their words) within 1000 trials, no cap on plant time. They give no
# network sizes for the cart-pole: 6 hidden units each, as Si and Wang's cart-pole networks (reference
# 5-6-1, critic 6-6-1, action 4-6-1), on Si and Wang's input scaling (CartPole.input_scale; s, in
# (-1, 1), unscaled).
plant:
  integrator: rk4
  # theta within +/-0.1 deg, theta' within +/-0.5 deg/s (rad, rad/s), the cart at rest
  init_half_width: [0.0017453292519943296, 0.0, 0.008726646259971648, 0.0]
# protocol.balance_steps 6000, max_trials 1000 and max_s null (no cap on plant time): the schema's
