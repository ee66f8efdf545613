"""slvsc_torch: self-learning variable structure control (Chen et al., Sensors 2012) in PyTorch.

The public surface is small: ``slvsc_torch.plants`` (batched Euler-Lagrange plants, the cart-pole),
``slvsc_torch.control`` (surface, utility, critic and action models), ``slvsc_torch.learning`` (the
online rule and the batched trainer), ``slvsc_torch.evaluation`` (the protocol) and
``load_controller(path, learner=0)``, a frozen controller from a checkpoint.
"""

__version__ = "0.2.0"  # the one version source: pyproject.toml reads it (CHANGELOG.md lists the versions)


def load_controller(path, learner: int = 0, device: str = "cpu"):
    """Learner ``learner``'s frozen controller from a checkpoint: states ``(..., 2n)`` -> forces ``(..., m)``.

    Needs only the checkpoint, which describes its models (no run config)."""
    from slvsc_torch.build import load_controller as _load

    return _load(path, learner, device)
