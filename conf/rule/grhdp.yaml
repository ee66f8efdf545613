# He, Ni and Fu's (2012) goal representation HDP (slvsc_torch/learning/grhdp.py): ADHDP with a
# reference network f(x, u) whose output sigma = bsig(f) the critic sees and learns from in place of
# the utility, trained through the critic against the primary reinforcement (Eq. 5's U). The critic
# is built one input wider (sigma). He, Ni and Fu's reference network for the cart-pole is a
# three-layer network; its size there is not given: 6 tanh units here, on (z, u/F).
_target_: slvsc_torch.learning.grhdp.GrHDP
reference:
  _target_: slvsc_torch.control.critic.MLPCritic
  hidden: 6
  head: joint
lr_reference: 0.03
reference_cycles: 1
reference_init_std: 0.1
