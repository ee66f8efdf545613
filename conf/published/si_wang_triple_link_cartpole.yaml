# @package _global_
# Si and Wang's direct HDP (rule=si_wang) on the triple-link inverted pendulum on a cart as He, Ni and Fu (2012) ran it
# (../shared/ANCHORS.md): their Eq. 33's Coulomb friction (cart 0.07, each joint 0.003, a smoothed
# sign: slvsc_torch/plants/triple_link_cartpole.py) besides the viscous terms; the cart driven by a
# voltage within +/-30 V from the action network's bipolar sigmoid output, 24.7125 N/V, so the force is
# the continuous F v with F = 741.375 N (rule.output: continuous), not F sign(v); sampling 5 ms, RK4;
# failure past 1.0 m of the cart or 20 deg of any link (the plant's); every trial starts with the link
# angles uniform within +/-1 deg and their rates within +/-1 deg/s (their "small band": ours), the cart at
# rest. Success: one trial of 6000 steps (Si and Wang's criteria, "the same" in He, Ni and Fu's words,
# as a count of steps: 30 s at 5 ms) within 3000 trials (He and Zhong 2018's cap), no cap on plant time.
# Inputs scaled by the failure limits, 1.0 m and 20 deg, and each rate by its coordinate's limit times
# Si and Wang's cart-pole ratio of rate to position scale (120 deg/s over 12 deg: 10 /s for the
# angles; 1.5 m/s over 2.4 m: 0.625 /s for the cart), in the plant's state order
# (y, theta1, theta2, theta3 and their rates).
# Networks: He, Ni and Fu's critic 10-20-1 and action 8-14-1; Si and Wang's critic has no s input, so
# it sees the 8 states and v: 9-20-1.
plant:
  cart_coulomb: 0.07
  joint_coulomb: 0.003
  integrator: rk4
  init_half_width: [0.0, 0.017453292519943295, 0.017453292519943295, 0.017453292519943295, 0.0, 0.017453292519943295, 0.017453292519943295, 0.017453292519943295]
critic:
  model:
    hidden: 20
    scale: [1.0, 0.3490658503988659, 0.3490658503988659, 0.3490658503988659, 0.625, 3.490658503988659, 3.490658503988659, 3.490658503988659]
actor:
  model:
    hidden: 14
    scale: [1.0, 0.3490658503988659, 0.3490658503988659, 0.3490658503988659, 0.625, 3.490658503988659, 3.490658503988659, 3.490658503988659]
rule:
  output: continuous
protocol:
  balance_steps: 6000
  max_trials: 3000
