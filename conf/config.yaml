# Main job: paper Section 5.2's settings (gamma, c0, tau, step sizes, 30 s of learning) with the model
# and learning choices measured in docs/results.md: RBF-linear critic (9 x 9 grid), surface action
# model (u = F sign(Wa . s/delta)), cart band delta2 = 12 instead of 24, failure cost 10, 5% action
# flips during learning, no action-model update on a failing step.
# `+experiment=paper` reads Section 5.2 literally.
# `slvsc_defaults` is every field of the schema in slvsc_torch/config.py at its default (registered in
# Hydra's ConfigStore when slvsc_torch.config is imported); the groups below add the plant and models.
# Every field is validated by slvsc_torch/config.py before any work starts.
defaults:
  - slvsc_defaults
  - plant: cartpole
  - critic: rbf
  - actor: surface
  - protocol: frozen
  - rule: adhdp  # after the groups a rule's yaml may override (rule=si_wang)
  # a published rule's setup on a plant (conf/published/RULE_PLANT.yaml, where a paper gives one):
  # rule=si_wang plant=triple_link_cartpole composes conf/published/si_wang_triple_link_cartpole.yaml
  - optional published: ${rule}_${plant}
  - _self_

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
