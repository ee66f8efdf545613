"""slvsc_torch: self-learning variable structure control (Li et al., Sensors 2012) in PyTorch."""

__version__ = "0.1.0"
