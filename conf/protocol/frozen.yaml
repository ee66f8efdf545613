# Learn for learn_s seconds of plant time, freeze the weights, and run eval.episodes fresh episodes per
# learner (slvsc_torch/evaluation/protocol.py): how good the controller left after learning is.
name: frozen
