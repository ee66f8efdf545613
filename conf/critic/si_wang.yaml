# Si and Wang's (2001) critic network, 5-6-1 (ANCHORS.md, from the Si lab's MATLAB code):
# J = w2 . bsig(W1 [x / scale, u/F]), bsig(q) = (1 - e^-q)/(1 + e^-q) = tanh(q/2), linear output,
# no biases (their equations have none). The state is divided component-wise by `scale`, in the
# plant's state order: on their cart-pole their [12 deg, 2.4 m, 120 deg/s, 1.5 m/s].
# Under rule=adhdp the critic sees u/F of the force applied (+/-1) and weights start N(0,
# critic.init_std^2); rule=si_wang feeds it the action network's continuous output, as their code
# does, and draws the weights from U[-1, 1].
# Their rule (inner cycles, step sizes, redraws) is rule=si_wang (conf/rule/si_wang.yaml).
model:
  _target_: slvsc_torch.control.critic.SiWangCritic
  hidden: 6
  # null: the plant's input_scale (their cart-pole's: CartPole.input_scale), else from its spec
  # (control.surface.input_scale_from_spec: each failure limit, each rate as 0.15 s of full input gives it)
  scale: null
