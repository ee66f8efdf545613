# @package _global_
# Si and Wang's direct HDP (rule=si_wang) on the cart-pole as the Si lab's MATLAB code runs it: the
# Barto cart-pole with their friction (conf/plant/cartpole.yaml's), +/-10 N (F sign(v)), every trial
# from the zero state, integrated by RK4 at 0.02 s (a stand-in for their ode45). Their code's trial
# succeeds after 5999 steps (its `while lfts < Tit`, Tit = 6000), within 1000 trials, with no cap on
# plant time. Their networks are conf/critic/si_wang.yaml's and conf/actor/si_wang.yaml's, on their
# inputs' scale (CartPole.input_scale).
plant:
  integrator: rk4
  init_half_width: [0.0, 0.0, 0.0, 0.0]
protocol:
  balance_steps: 5999  # max_trials 1000 and max_s null (no cap on plant time): the schema's
