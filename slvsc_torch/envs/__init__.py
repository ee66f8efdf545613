"""Gymnasium environments around the plants, for comparisons with off-the-shelf RL (``bench`` extra).

Importing this package registers one id per entry of ``slvsc_torch.plants.PLANTS`` with Gymnasium
when gymnasium is installed, as ``import ale_py`` does for the Atari ids. The id is
``env_id(cls)``, ``"slvsc_torch/<class name>-v0"``::

    import gymnasium, slvsc_torch.envs
    env = gymnasium.make("slvsc_torch/CartPole-v0")          # ENV_ID
    env = gymnasium.make("slvsc_torch/CartPole-v0", mu_c=0.0)  # extra keywords go to the plant

Every id is ``PlantEnv`` (``slvsc_torch.envs.plant_env``) around the plant, except the cart-pole's,
which is its thin subclass ``CartPoleEnv`` (``slvsc_torch.envs.gym_cartpole``). Registration names the
entry points and imports neither module; without gymnasium the import still works and registers
nothing. ``PlantEnv`` and ``CartPoleEnv`` load their module (which needs gymnasium) on first use.
"""

from __future__ import annotations

import importlib.util

ENV_ID = "slvsc_torch/CartPole-v0"  # env_id(CartPole)
PLANT_ENV_ENTRY_POINT = "slvsc_torch.envs.plant_env:PlantEnv"
# plants with an environment class of their own (keyed by class path); the others get PlantEnv
ENTRY_POINTS = {"slvsc_torch.plants.cartpole.CartPole": "slvsc_torch.envs.gym_cartpole:CartPoleEnv"}

__all__ = ["ENV_ID", "CartPoleEnv", "PlantEnv", "env_id", "env_ids", "register"]


def env_id(plant_cls: type) -> str:
    """The Gymnasium id of a plant class: ``"slvsc_torch/<class name>-v0"``."""
    return f"slvsc_torch/{plant_cls.__name__}-v0"


def _class_path(plant_cls: type) -> str:
    return f"{plant_cls.__module__}.{plant_cls.__qualname__}"


def env_ids() -> dict[str, str]:
    """``{PLANTS key: Gymnasium id}`` for every plant of ``slvsc_torch.plants.PLANTS``."""
    from slvsc_torch.plants import PLANTS

    ids = {name: env_id(cls) for name, cls in PLANTS.items()}
    clashes = sorted(i for i in set(ids.values()) if list(ids.values()).count(i) > 1)
    if clashes:
        raise ValueError(f"PLANTS entries share a class name, so their Gymnasium ids clash: {clashes}")
    return ids


def register() -> bool:
    """Register one id per ``PLANTS`` entry (idempotent): 500-step episodes like ``CartPole-v1``.

    Returns False, registering nothing, when gymnasium is not installed.
    """
    if importlib.util.find_spec("gymnasium") is None:
        return False
    import gymnasium

    from slvsc_torch.plants import PLANTS

    for name, id_ in env_ids().items():
        if id_ in gymnasium.registry:
            continue
        path = _class_path(PLANTS[name])
        if path in ENTRY_POINTS:
            entry_point, kwargs = ENTRY_POINTS[path], {}
        else:
            entry_point, kwargs = PLANT_ENV_ENTRY_POINT, {"plant": path}
        gymnasium.register(
            id=id_, entry_point=entry_point, kwargs=kwargs, max_episode_steps=500, reward_threshold=475.0
        )
    return True


register()


def __getattr__(name: str):
    if name in ("CartPoleEnv", "PlantEnv"):
        if importlib.util.find_spec("gymnasium") is None:
            raise ImportError(
                f"slvsc_torch.envs.{name} needs gymnasium: pip install gymnasium "
                "(it is in the dev and bench extras)"
            )
        if name == "CartPoleEnv":
            from slvsc_torch.envs import gym_cartpole

            return gym_cartpole.CartPoleEnv
        from slvsc_torch.envs import plant_env

        return plant_env.PlantEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
