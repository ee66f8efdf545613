"""The paper's cart-pole (Section 5.1) as a Gymnasium environment, shaped like ``CartPole-v1``.

``CartPoleEnv`` is ``PlantEnv(CartPole(**plant_kwargs))`` (see ``slvsc_torch.envs.plant_env``): two
discrete actions (0: ``-F``, 1: ``+F``, Section 5.2's Omega = {-10, 10} N, ``input_limits``), the
observation is the plant state ``(theta, y, theta', y')`` in float32 (Gymnasium's CartPole orders it
``(y, y', theta, theta')``), reward +1 per step survived, and an episode terminates when
``|theta| > 12 deg`` or ``|y| > 2.4 m`` (Barto et al. 1983, the limits of the library's trainer and
evaluation protocol). Starts are the protocol's ``theta0 ~ U[-0.1, 0.1]`` rad, other states 0.

The dynamics are ``slvsc_torch.plants.CartPole.step`` in float64 (friction on by default), so an
environment step equals the plant step on the same state bit for bit.
"""

from __future__ import annotations

from collections.abc import Sequence

from slvsc_torch.envs import ENV_ID, register  # registered on import of slvsc_torch.envs
from slvsc_torch.envs.plant_env import PlantEnv
from slvsc_torch.plants.cartpole import THETA_LIMIT, Y_LIMIT, CartPole

PROTOCOL_HALF_WIDTH = CartPole.init_half_width  # theta0 ~ U[-0.1, 0.1] rad, the other states 0


class CartPoleEnv(PlantEnv):
    """``CartPole-v1``'s interface around the paper's cart-pole.

    Args:
        init_half_width: reset states are uniform in ``[-w_i, w_i]`` per state component (default:
            the plant's, ``PROTOCOL_HALF_WIDTH``).
        max_episode_steps: truncate after this many steps (``None``: never; ``gymnasium.make(ENV_ID)``
            adds a 500-step ``TimeLimit`` like ``CartPole-v1``).
        render_mode: only ``None`` (no rendering).
        **plant_kwargs: passed to ``CartPole`` (``equations``, ``mu_c``, ``integrator``,
            ``input_limits=[F]``...).

    ``reset(options={"state": x0})`` starts from the given state instead of a random one. The float64
    plant state is ``env.state``.
    """

    metadata = {"render_modes": [], "render_fps": 50}

    def __init__(
        self,
        init_half_width: Sequence[float] | None = None,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        **plant_kwargs,
    ) -> None:
        plant = CartPole(**plant_kwargs)
        super().__init__(
            plant,
            init_half_width=init_half_width,
            max_episode_steps=max_episode_steps,
            render_mode=render_mode,
        )
        self.force_mag = plant.force_mag
        self.theta_limit, self.y_limit = (float(v) for v in self.failure_limits[:2])


__all__ = ["ENV_ID", "PROTOCOL_HALF_WIDTH", "THETA_LIMIT", "Y_LIMIT", "CartPoleEnv", "register"]
