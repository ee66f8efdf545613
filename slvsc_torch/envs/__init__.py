"""Gymnasium environments around the plants, for comparisons with off-the-shelf RL (``bench`` extra).

Importing this package does not import gymnasium: ``CartPoleEnv`` and ``register`` load
``slvsc_torch.envs.gym_cartpole`` (and gymnasium) on first use. ``gymnasium.make`` finds the id once
that module is imported, or directly as
``gymnasium.make("slvsc_torch.envs.gym_cartpole:slvsc_torch/CartPole-v0")``.
"""

from __future__ import annotations

ENV_ID = "slvsc_torch/CartPole-v0"

__all__ = ["ENV_ID", "CartPoleEnv", "register"]


def __getattr__(name: str):
    if name in ("CartPoleEnv", "register"):
        from slvsc_torch.envs import gym_cartpole

        return getattr(gym_cartpole, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
