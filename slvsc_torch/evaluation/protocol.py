"""The evaluation protocol: frozen controllers, fresh episodes, the success rule.

After learning, the weights are fixed (end of Section 4.2) and every learner runs ``episodes`` fresh
episodes of ``episode_s`` seconds from new random initial states. A learner succeeds when, in every
episode, no failure limit is crossed and ``|theta| <= theta_band`` for all ``t >= settle_s``.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from slvsc_torch.control.controller import SelfLearningController
from slvsc_torch.evaluation.metrics import wilson_interval
from slvsc_torch.plants.base import EulerLagrangePlant, out_of_bounds
from slvsc_torch.rng import STREAM_EVAL, random_states


@dataclass
class EvalResult:
    success: torch.Tensor  # (N,) bool
    failed: torch.Tensor  # (N, E) bool: a failure limit crossed in that episode
    max_abs_theta: torch.Tensor  # (N,) largest |theta| for t >= settle_s over all episodes
    trajectory: torch.Tensor | None  # (T, 2n): learner 0, episode 0, if recorded

    def summary(self) -> dict:
        n = int(self.success.numel())
        k = int(self.success.sum())
        lo, hi = wilson_interval(k, n)
        return {
            "success_rate": k / n,
            "success_ci95": [lo, hi],
            "n_learners": n,
            "final_abs_theta_max": float(self.max_abs_theta.float().median()),
        }


@torch.no_grad()
def evaluate(
    controller: SelfLearningController,
    plant: EulerLagrangePlant,
    *,
    episodes: int,
    episode_s: float,
    settle_s: float,
    theta_band: float,
    init_half_width: list[float],
    limits: list[float],
    seed: int,
    dtype: torch.dtype = torch.float32,
    start: torch.Tensor | None = None,
    record: bool = False,
) -> EvalResult:
    """Run every learner's frozen controller for ``episodes`` episodes at once, shape ``(N, E, 2n)``.

    ``start`` (shape ``(N, 2n)``) replaces episode 0's random start, e.g. to continue from the last
    learning state for Figure 2.
    """
    device = controller.delta.device
    n = controller.n_learners
    ids = torch.arange(n, device=device).view(n, 1)
    counter = torch.arange(episodes, device=device).view(1, episodes)
    x = random_states(seed, ids, counter, init_half_width, STREAM_EVAL, dtype)
    if start is not None:
        x[:, 0] = start.to(dtype)
    limits_t = torch.tensor([float(v) for v in limits], dtype=dtype, device=device)
    steps = int(round(episode_s / plant.tau))
    settle = int(round(settle_s / plant.tau))
    failed = out_of_bounds(x, limits_t)
    max_theta = torch.zeros(n, episodes, dtype=dtype, device=device)
    traj = [x[0, 0].clone()] if record else None
    for k in range(1, steps + 1):
        x_next = plant.step(x, controller.act(x))
        newly = out_of_bounds(x_next, limits_t) & ~failed
        failed |= newly
        # a failed episode stops where it failed; its |theta| stays in the record
        x = torch.where(failed.unsqueeze(-1) & ~newly.unsqueeze(-1), x, x_next)
        if k >= settle:
            theta = x[..., 0].abs().nan_to_num(nan=float("inf"))
            max_theta = torch.maximum(max_theta, theta)
        if record:
            traj.append(x[0, 0].clone())
    success = ~failed.any(-1) & (max_theta <= theta_band).all(-1)
    return EvalResult(
        success=success,
        failed=failed,
        max_abs_theta=max_theta.amax(-1),
        trajectory=torch.stack(traj) if record else None,
    )
