"""Checkpoints, TensorBoard logging and the Figure 2 plot (no learning logic here)."""
