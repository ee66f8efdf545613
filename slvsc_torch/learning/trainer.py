"""Many independent learners, each with its own plant, learning online (Section 4.2 and 5.2).

The trainer owns the plant states and counters and calls the learning rule once per sampling step.
It knows nothing about Hydra, TensorBoard or files; the scripts wire those to it.
"""

from __future__ import annotations

import torch

from slvsc_torch import rng
from slvsc_torch.control.controller import SelfLearningController
from slvsc_torch.learning.adhdp import ADHDP, transition_cost
from slvsc_torch.plants.base import EulerLagrangePlant, out_of_bounds
from slvsc_torch.rng import STREAM_EXPLORE, STREAM_INIT, random_states


class Trainer:
    """``N`` learners stepping their own plants and learning at every sampling step.

    On a failure (``out_of_bounds``) the learner's plant restarts from a fresh random state drawn for
    that learner and step, and ``failures`` counts it.

    ``explore`` (default 0, the paper's rule) is the probability that, during learning only, the
    applied force is replaced by the other element of Omega; the paper applies the action model's
    output, but a deterministic bang-bang action leaves the critic's ``u`` dependence (Eq. 14, 18)
    unobserved near most states, so flipping a few actions lets ``J(x, u)`` see both forces. Omega is
    the symmetric ``{-F, +F}``, so the other element is ``-u``.
    """

    def __init__(
        self,
        plant: EulerLagrangePlant,
        controller: SelfLearningController,
        adhdp: ADHDP,
        seed: int,
        init_half_width: list[float],
        limits: list[float],
        dtype: torch.dtype = torch.float32,
        explore: float = 0.0,
    ) -> None:
        if not 0.0 <= explore <= 1.0:
            raise ValueError(f"explore={explore!r} is not allowed; it must be in [0, 1]")
        self.explore = float(explore)
        self.plant, self.controller, self.adhdp = plant, controller, adhdp
        self.seed, self.dtype = int(seed), dtype
        self.device = controller.delta.device
        n = controller.n_learners
        self.learner_ids = torch.arange(n, device=self.device)
        self.init_half_width = list(init_half_width)
        self.limits = torch.tensor([float(v) for v in limits], dtype=dtype, device=self.device)
        self.step_count = 0
        self.failures = torch.zeros(n, dtype=torch.long, device=self.device)
        self.x = self._fresh(torch.zeros(n, dtype=torch.long, device=self.device))

    def _fresh(self, counter: torch.Tensor) -> torch.Tensor:
        return random_states(
            self.seed, self.learner_ids, counter, self.init_half_width, STREAM_INIT, self.dtype
        )

    def learn_step(self, record: bool = False, learn: bool = True) -> dict[str, torch.Tensor] | None:
        """One sampling step for every learner: act, step the plant, learn, restart failures.

        ``learn=False`` runs the same step with the weights left as they are (the untrained baseline).
        """
        ctrl = self.controller
        x = self.x
        u = ctrl.act(x)
        if self.explore > 0.0:
            draw = rng.uniform(
                self.seed,
                self.learner_ids,
                torch.full_like(self.learner_ids, self.step_count),
                STREAM_EXPLORE,
                x.dtype,
            )
            u = torch.where((draw < self.explore).unsqueeze(-1), -u, u)
        x_next = self.plant.step(x, u)
        failed = out_of_bounds(x_next, self.limits)
        finite = x_next.isfinite().all(-1, keepdim=True)
        x_next = torch.where(finite, x_next, x)  # a non-finite state is a failure; it never reaches Wc
        s_next, U_next = transition_cost(x_next, ctrl.c0, ctrl.delta)
        U_next = torch.where(failed, torch.ones_like(U_next), U_next)
        if learn:
            stats = self.adhdp.update(x, u, x_next, U_next, failed)
        else:
            zeros = torch.zeros_like(U_next)
            with torch.no_grad():
                stats = {"J": self.controller.J(x, u), "e_c": zeros, "e_a": zeros}
        self.step_count += 1
        self.failures += failed.long()
        restart = self._fresh(torch.full_like(self.learner_ids, self.step_count))
        self.x = torch.where(failed.unsqueeze(-1), restart, x_next)
        if not record:
            return None
        return {"x": x_next, "s": s_next, "U": U_next, "u": u[..., 0], "failed": failed, **stats}

    def state_dict(self) -> dict:
        return {
            "x": self.x,
            "step_count": self.step_count,
            "failures": self.failures,
            "adhdp": self.adhdp.state_dict(),
            "controller": self.controller.state_dict(),
        }

    def load_state_dict(self, state: dict) -> None:
        self.controller.load_state_dict(state["controller"])
        self.x = state["x"].to(self.device, self.dtype)
        self.step_count = int(state["step_count"])
        self.failures = state["failures"].to(self.device)
        self.adhdp.load_state_dict(state["adhdp"])
