# The paper's rule (slvsc_torch/learning/adhdp.py): the critic by Eq. (15)-(16), the action model by
# Eq. (17)-(18), through autograd. Its settings are the config's own fields (gamma, lr_*, critic.*,
# actor.*, failure.*, noise.*); it takes no argument of its own.
_target_: slvsc_torch.learning.adhdp.ADHDP
