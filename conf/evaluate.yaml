# scripts/evaluate.py: the checkpoint's own config, with explicit overrides (eval.*, plant parameters).
defaults:
  - config
  - _self_

checkpoint: null
