# @package hydra.sweeper
# Optuna search for the best success rate (pip install -e ".[sweep]"; train.py returns success_rate):
#   python scripts/train.py -m hydra/sweeper=optuna_gamma
#   python scripts/train.py -m hydra/sweeper=optuna_gamma hydra.sweeper.n_trials=40 \
#       'hydra.sweeper.params.lr_critic=interval(0.01, 0.1)'
# The file cannot be named optuna.yaml: Hydra would match it against the plugin's own `optuna` schema and
# refuse the combination. The best parameters land in multirun/DATE/TIME/optimization_results.yaml.
defaults:
  - optuna

direction: maximize
study_name: slvsc_torch
n_trials: 20
n_jobs: 1           # trials one after another; each trial uses `threads` torch threads
sampler:
  seed: 0
params:
  gamma: interval(0.9, 0.98)
