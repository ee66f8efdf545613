"""Any ``EulerLagrangePlant`` as a Gymnasium environment, built from the plant's spec alone.

- Observation: the plant state ``x = (q, q')`` in float32, ``Box`` of shape ``(2n,)``. A state with a
  failure limit ``L_i`` is bounded by ``+/-2 L_i`` (as Gymnasium's ``CartPole-v1``: the state of the
  step that fails still lies inside the space); one without is bounded by float32's largest value
  (an infinite bound makes Gymnasium's ``check_env`` warn).
- Actions: ``Discrete(2 ** m)``, the vertices of Omega = ``prod_i {-F_i, +F_i}`` (``input_limits``) in
  the order of ``itertools.product((-1, +1), repeat=m)``, which is also ``OutputMap.elements``: bit
  ``m - 1 - i`` of the action gives actuator ``i`` its sign (0: ``-F_i``, 1: ``+F_i``), so actuator 0
  is the most significant bit. For ``m = 1``: 0 is ``-F``, 1 is ``+F``; for ``m = 2``: 0 is
  ``(-F_1, -F_2)``, 1 is ``(-F_1, +F_2)``, 2 is ``(+F_1, -F_2)``, 3 is ``(+F_1, +F_2)``.
  ``env.forces[action]`` is that vertex (float64, shape ``(2 ** m, m)``).
- Reward +1 per step survived (the step that fails counts too, then 0); an episode terminates when
  any ``|x_i|`` exceeds its ``failure_limits`` entry or the state is not finite (the rule of
  ``slvsc_torch.plants.base.out_of_bounds``, the trainer's and evaluation protocol's).
- Starts are uniform in ``[-w_i, w_i]`` with ``w = init_half_width`` (the plant's by default), drawn
  from ``self.np_random`` (seeded by ``reset(seed=...)``); ``reset(options={"state": x0})`` starts from
  ``x0`` and ``reset(options={"init_half_width": w})`` draws from another box for that episode.

The dynamics are ``plant.step`` on the float64 state ``env.state``, so an environment step equals the
plant step on the same state bit for bit.
"""

from __future__ import annotations

import importlib
import itertools
import math
from collections.abc import Sequence

import gymnasium
import numpy as np
import torch
from gymnasium import spaces

from slvsc_torch.plants.base import EulerLagrangePlant


def resolve_plant_class(path: str) -> type[EulerLagrangePlant]:
    """A plant class from a ``slvsc_torch.plants.PLANTS`` key (``"cartpole"``) or a class path
    (``"package.module.Class"``, as a config's ``_target_``, or ``"package.module:Class"``)."""
    from slvsc_torch.plants import PLANTS

    if path in PLANTS:
        return PLANTS[path]
    module_name, sep, attr = path.partition(":") if ":" in path else path.rpartition(".")
    if not sep or not module_name or not attr:
        raise ValueError(
            f"plant={path!r} is not known; give a key of slvsc_torch.plants.PLANTS {sorted(PLANTS)} "
            "or a class path such as 'slvsc_torch.plants.CartPole'"
        )
    obj = importlib.import_module(module_name)
    for part in attr.split("."):
        obj = getattr(obj, part)
    if not (isinstance(obj, type) and issubclass(obj, EulerLagrangePlant)):
        raise ValueError(f"plant={path!r} is {obj!r}, not an EulerLagrangePlant subclass")
    return obj


class PlantEnv(gymnasium.Env):
    """A Gymnasium environment around any ``EulerLagrangePlant`` (see the module docstring).

    Args:
        plant: an ``EulerLagrangePlant`` instance, or its class, a ``PLANTS`` key or a class path;
            a class or a name is built with ``plant_kwargs``.
        init_half_width: reset states are uniform in ``[-w_i, w_i]`` per state (default: the plant's
            ``init_half_width``); each ``w_i`` must lie within its failure limit.
        max_episode_steps: truncate after this many steps (``None``: never; the registered ids add a
            500-step ``TimeLimit`` like ``CartPole-v1``).
        render_mode: only ``None`` (no rendering).
        **plant_kwargs: the plant's constructor arguments, when ``plant`` is not an instance.

    The float64 plant state is ``env.state``; ``env.failure_limits`` has ``inf`` where the plant has no
    limit.
    """

    metadata = {"render_modes": [], "render_fps": 50}
    action_space: spaces.Discrete

    def __init__(
        self,
        plant: EulerLagrangePlant | type[EulerLagrangePlant] | str,
        init_half_width: Sequence[float] | None = None,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        **plant_kwargs,
    ) -> None:
        if render_mode is not None:
            raise ValueError(f"render_mode={render_mode!r} is not supported; allowed: [None]")
        if isinstance(plant, str):
            plant = resolve_plant_class(plant)
        if isinstance(plant, type):
            plant = plant(**plant_kwargs)
        elif plant_kwargs:
            raise TypeError(f"plant is an instance; the plant arguments {sorted(plant_kwargs)} do not apply")
        if not isinstance(plant, EulerLagrangePlant):
            raise TypeError(f"plant={plant!r} is not an EulerLagrangePlant")
        plant.check_spec()
        self.plant = plant
        self.tau = plant.tau
        fps = 1.0 / plant.tau
        self.metadata = {**type(self).metadata, "render_fps": round(fps) if fps == round(fps) else fps}
        self.n_state = 2 * plant.n_coords
        self.state_names = tuple(plant.state_names)
        self.failure_limits = np.array(
            [math.inf if v is None else float(v) for v in plant.failure_limits], dtype=np.float64
        )
        self.init_half_width = self._half_width(
            plant.init_half_width if init_half_width is None else init_half_width
        )
        if max_episode_steps is not None and max_episode_steps < 1:
            raise ValueError(f"max_episode_steps={max_episode_steps!r} is not allowed; it must be >= 1")
        self.max_episode_steps = max_episode_steps
        self.render_mode = None

        big = np.finfo(np.float32).max
        high = np.where(np.isfinite(self.failure_limits), 2 * self.failure_limits, big).astype(np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        m = plant.n_inputs
        signs = np.array(list(itertools.product((-1.0, 1.0), repeat=m)), dtype=np.float64)
        self.forces = signs * np.asarray(plant.input_limits, dtype=np.float64)  # (2^m, m)
        self.forces.flags.writeable = False
        self._forces = tuple(torch.from_numpy(f.copy()) for f in self.forces)
        self.action_space = spaces.Discrete(len(self.forces))
        self.state: np.ndarray | None = None
        self._elapsed = 0
        self._steps_beyond_terminated: int | None = None

    def _half_width(self, half_width: Sequence[float]) -> np.ndarray:
        w = np.asarray(half_width, dtype=np.float64)
        n = self.n_state
        if w.shape != (n,) or not np.all(np.isfinite(w)) or np.any(w < 0):
            raise ValueError(
                f"init_half_width={w.tolist()!r} is not allowed; it needs {n} finite values >= 0"
            )
        if np.any(w > self.failure_limits):
            limits = ", ".join(
                f"|{name}| <= {lim:.4g}"
                for name, lim in zip(self.state_names, self.failure_limits, strict=True)
                if math.isfinite(lim)
            )
            raise ValueError(
                f"init_half_width={w.tolist()!r} is not allowed; starts must lie inside the failure "
                f"limits ({limits})"
            )
        return w

    def failed(self, state: np.ndarray) -> bool:
        """Any ``|x_i|`` beyond its failure limit, or a non-finite state: the trial ends."""
        return not (np.all(np.abs(state) <= self.failure_limits) and np.isfinite(state).all())

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "state" in options:
            state = np.array(options["state"], dtype=np.float64)
            if state.shape != (self.n_state,):
                raise ValueError(
                    f"options['state'] needs {self.n_state} values {self.state_names}, got {state.shape}"
                )
        else:
            w = self._half_width(options.get("init_half_width", self.init_half_width))
            state = self.np_random.uniform(-w, w).astype(np.float64)
        self.state = state
        self._elapsed = 0
        self._steps_beyond_terminated = None
        return self.state.astype(np.float32), {}

    def _action_error(self, action) -> ValueError:
        n = self.action_space.n
        allowed = "0 (-F) or 1 (+F)" if n == 2 else f"0 .. {n - 1} (the vertices of Omega)"
        return ValueError(f"action={action!r} is not allowed; allowed: {allowed}")

    def step(self, action):
        if self.state is None:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        if not self.action_space.contains(action):
            raise self._action_error(action)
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


__all__ = ["PlantEnv", "resolve_plant_class"]
