"""The paper's cart-pole (Section 5.1) as a Gymnasium environment, shaped like ``CartPole-v1``.

Two discrete actions (0: ``-force_mag``, 1: ``+force_mag``, Section 5.2's Omega = {-10, 10} N), the
observation is the plant state ``(theta, y, theta', y')`` in float32 (Gymnasium's CartPole orders it
``(y, y', theta, theta')``), reward +1 per step survived, and an episode terminates when
``|theta| > 12 deg`` or ``|y| > 2.4 m`` (Barto et al. 1983, the limits of the library's trainer and
evaluation protocol). Starts are the protocol's ``theta0 ~ U[-0.1, 0.1]`` rad, other states 0.

The dynamics are ``slvsc_torch.plants.CartPole.step`` in float64 (friction on by default), so an
environment step equals the plant step on the same state bit for bit.
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium
import numpy as np
import torch
from gymnasium import spaces

from slvsc_torch.envs import ENV_ID, register  # registered on import of slvsc_torch.envs
from slvsc_torch.plants.cartpole import THETA_LIMIT, Y_LIMIT, CartPole

PROTOCOL_HALF_WIDTH = (0.1, 0.0, 0.0, 0.0)  # theta0 ~ U[-0.1, 0.1] rad, the other states 0


class CartPoleEnv(gymnasium.Env):
    """``CartPole-v1``'s interface around the paper's cart-pole.

    Args:
        init_half_width: reset states are uniform in ``[-w_i, w_i]`` per state component.
        max_episode_steps: truncate after this many steps (``None``: never; ``gymnasium.make(ENV_ID)``
            adds a 500-step ``TimeLimit`` like ``CartPole-v1``).
        render_mode: only ``None`` (no rendering).
        **plant_kwargs: passed to ``CartPole`` (``equations``, ``mu_c``, ``integrator``, ``force_mag``...).

    ``reset(options={"state": x0})`` starts from the given state instead of a random one. The float64
    plant state is ``env.state``.
    """

    metadata = {"render_modes": [], "render_fps": 50}

    def __init__(
        self,
        init_half_width: Sequence[float] = PROTOCOL_HALF_WIDTH,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        **plant_kwargs,
    ) -> None:
        if render_mode is not None:
            raise ValueError(f"render_mode={render_mode!r} is not supported; allowed: [None]")
        self.plant = CartPole(**plant_kwargs)
        self.tau = self.plant.tau
        self.force_mag = self.plant.force_mag
        self.init_half_width = self._half_width(init_half_width)
        if max_episode_steps is not None and max_episode_steps < 1:
            raise ValueError(f"max_episode_steps={max_episode_steps!r} is not allowed; it must be >= 1")
        self.max_episode_steps = max_episode_steps
        self.render_mode = None
        self.theta_limit, self.y_limit = THETA_LIMIT, Y_LIMIT
        big = np.finfo(np.float32).max
        high = np.array([2 * THETA_LIMIT, 2 * Y_LIMIT, big, big], dtype=np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self.action_space = spaces.Discrete(2)
        self._forces = (
            torch.tensor([-self.force_mag], dtype=torch.float64),
            torch.tensor([self.force_mag], dtype=torch.float64),
        )
        self.state: np.ndarray | None = None
        self._elapsed = 0
        self._steps_beyond_terminated: int | None = None

    def _half_width(self, w: Sequence[float]) -> np.ndarray:
        w = np.asarray(w, dtype=np.float64)
        if w.shape != (4,) or not np.all(np.isfinite(w)) or np.any(w < 0):
            raise ValueError(f"init_half_width={w.tolist()!r} is not allowed; it needs 4 finite values >= 0")
        if w[0] > THETA_LIMIT or w[1] > Y_LIMIT:
            raise ValueError(
                f"init_half_width={w.tolist()!r} is not allowed; starts must lie inside the failure "
                f"limits (|theta| <= {THETA_LIMIT:.4f} rad, |y| <= {Y_LIMIT} m)"
            )
        return w

    def failed(self, state: np.ndarray) -> bool:
        """``|theta| > 12 deg`` or ``|y| > 2.4 m`` (or a non-finite state): the trial ends."""
        theta, y = state[0], state[1]
        return not (abs(theta) <= self.theta_limit and abs(y) <= self.y_limit and np.isfinite(state).all())

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "state" in options:
            state = np.array(options["state"], dtype=np.float64)
            if state.shape != (4,):
                raise ValueError(f"options['state'] needs 4 values (theta, y, theta', y'), got {state.shape}")
        else:
            w = self._half_width(options.get("init_half_width", self.init_half_width))
            state = self.np_random.uniform(-w, w).astype(np.float64)
        self.state = state
        self._elapsed = 0
        self._steps_beyond_terminated = None
        return self.state.astype(np.float32), {}

    def step(self, action):
        if self.state is None:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"action={action!r} is not allowed; allowed: 0 (-force_mag) or 1 (+force_mag)")
        with torch.no_grad():
            x = self.plant.step(torch.from_numpy(self.state), self._forces[int(action)])
        self.state = x.numpy()
        self._elapsed += 1
        terminated = self.failed(self.state)
        if not terminated:
            reward = 1.0
        elif self._steps_beyond_terminated is None:
            self._steps_beyond_terminated = 0
            reward = 1.0  # as CartPole-v1: the step that fails still counts
        else:
            if self._steps_beyond_terminated == 0:
                gymnasium.logger.warn("step() called after the episode terminated; call reset() first")
            self._steps_beyond_terminated += 1
            reward = 0.0
        truncated = self.max_episode_steps is not None and self._elapsed >= self.max_episode_steps
        return self.state.astype(np.float32), reward, terminated, truncated, {}

    def render(self):
        return None


__all__ = ["ENV_ID", "PROTOCOL_HALF_WIDTH", "CartPoleEnv", "register"]
