"""Gymnasium environments around the plants, for comparisons with off-the-shelf RL (``bench`` extra).

Importing this package registers ``ENV_ID`` with Gymnasium when gymnasium is installed, as
``import ale_py`` does for the Atari ids::

    import gymnasium, slvsc_torch.envs
    env = gymnasium.make("slvsc_torch/CartPole-v0")

Registration names the entry point and does not import the environment module; without gymnasium
the import still works and registers nothing. ``CartPoleEnv`` loads ``slvsc_torch.envs.gym_cartpole``
(which needs gymnasium) on first use.
"""

from __future__ import annotations

import importlib.util

ENV_ID = "slvsc_torch/CartPole-v0"

__all__ = ["ENV_ID", "CartPoleEnv", "register"]


def register() -> bool:
    """Register ``ENV_ID`` (idempotent): 500-step episodes like ``CartPole-v1``.

    Returns False, registering nothing, when gymnasium is not installed.
    """
    if importlib.util.find_spec("gymnasium") is None:
        return False
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID,
            entry_point="slvsc_torch.envs.gym_cartpole:CartPoleEnv",
            max_episode_steps=500,
            reward_threshold=475.0,
        )
    return True


register()


def __getattr__(name: str):
    if name == "CartPoleEnv":
        if importlib.util.find_spec("gymnasium") is None:
            raise ImportError(
                "slvsc_torch.envs.CartPoleEnv needs gymnasium: pip install gymnasium "
                "(it is in the dev and bench extras)"
            )
        from slvsc_torch.envs import gym_cartpole

        return gym_cartpole.CartPoleEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
