"""The online learning rule of Section 4.2: critic by the Bellman error, action model by ``J^2/2``.

One call of ``ADHDP.update`` is one sampling step of learning for every learner at once:

- critic, Eq. (15)-(16): ``e_c = J(x_n, u_n) - [U_{n+1} + gamma J(x_{n+1}, u_{n+1})]``,
  ``W_c <- W_c - l_c dE_c/dW_c`` with ``E_c = e_c^2 / 2``. Semi-gradient by default (the target is
  held fixed); ``bellman="residual"`` differentiates through both terms of the chained error.
- action model, Eq. (17)-(18): ``e_a = J(x_n, u(x_n))``, ``W_a <- W_a - l_a dE_a/dW_a`` with
  ``E_a = e_a^2 / 2``, back-propagated through the critic into ``u`` and into ``W_a`` (straight-through
  the bang-bang map, see ``control/omega.py``).

Index convention: ``J(x_n, u_n)`` estimates ``sum_{i > n} gamma^{i-n-1} U_i``, the cost the action
``u_n`` brings; the paper's Eq. (6) also counts ``U_n``, which does not depend on ``u_n``.
A failed trial (the paper is silent; as in Si and Wang 2001) ends with the fixed target
``failure_cost`` and no bootstrap; ``failure_cost=None`` bootstraps through the failed state instead.
The paper's Eq. (15) is written with the indices shifted (``e_c(n+1) = B J(n) - J(n+1)``); the
standard temporal-difference reading above is what its Eq. (13) iteration means.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from slvsc_torch.control.controller import SelfLearningController
from slvsc_torch.control.surface import sliding_surface, utility

BELLMAN = ("semi_gradient", "residual")


@dataclass
class ADHDPSettings:
    gamma: float = 0.95
    lr_critic: float = 0.03
    lr_actor: float = 0.03
    critic_cycles: int = 1
    actor_cycles: int = 1
    bellman: str = "semi_gradient"
    failure_cost: float | None = 20.0


class ADHDP:
    """Batched online updates of Eq. (15)-(18) with per-learner divergence containment.

    A learner whose weights would become non-finite keeps its previous weights and is marked
    ``diverged``; it gets no further updates, and the other learners are untouched.
    """

    def __init__(self, controller: SelfLearningController, settings: ADHDPSettings) -> None:
        if settings.bellman not in BELLMAN:
            raise ValueError(f"bellman={settings.bellman!r} is not known; allowed: {list(BELLMAN)}")
        self.controller, self.settings = controller, settings
        device = controller.delta.device
        self.diverged = torch.zeros(controller.n_learners, dtype=torch.bool, device=device)

    def _sgd(self, params: list[torch.nn.Parameter], loss: torch.Tensor, lr: float) -> None:
        grads = torch.autograd.grad(loss, params)
        with torch.no_grad():
            keep = (~self.diverged).to(params[0].dtype)
            new = [
                p - lr * g * keep.view(-1, *([1] * (p.dim() - 1))) for p, g in zip(params, grads, strict=True)
            ]
            finite = torch.stack([w.reshape(w.shape[0], -1).isfinite().all(1) for w in new]).all(0)
            self.diverged |= ~finite
            for p, w in zip(params, new, strict=True):
                p.copy_(torch.where(self.diverged.view(-1, *([1] * (p.dim() - 1))), p, w))

    def critic_targets(self, x_next, U_next, failed):
        """``U_{n+1} + gamma J(x_{n+1}, u_{n+1})``, or ``failure_cost`` where the trial failed."""
        ctrl, st = self.controller, self.settings
        u_next = ctrl.act(x_next)
        J_next = ctrl.J(x_next, u_next)
        target = U_next + st.gamma * J_next
        if st.failure_cost is not None:
            target = torch.where(failed, torch.full_like(target, st.failure_cost), target)
        return target

    def update(self, x, u, x_next, U_next, failed) -> dict[str, torch.Tensor]:
        """One learning step for all learners; returns per-learner ``J``, ``e_c``, ``e_a``."""
        ctrl, st = self.controller, self.settings
        critic_params = list(ctrl.critic.parameters())
        e_c = J = None
        for _ in range(st.critic_cycles):
            with torch.enable_grad():
                if st.bellman == "residual":
                    u_next = ctrl.act(x_next)
                    target = U_next + st.gamma * ctrl.J(x_next, u_next)
                    if st.failure_cost is not None:
                        target = torch.where(failed, torch.full_like(target, st.failure_cost), target)
                else:
                    with torch.no_grad():
                        target = self.critic_targets(x_next, U_next, failed)
                J = ctrl.J(x, u)
                e_c = J - target
                self._sgd(critic_params, 0.5 * (e_c**2).sum(), st.lr_critic)
        e_a = torch.zeros_like(e_c)
        if ctrl.actor is not None:
            actor_params = list(ctrl.actor.parameters())
            for _ in range(st.actor_cycles):
                with torch.enable_grad():
                    e_a = ctrl.J(x, ctrl.action(x))
                    self._sgd(actor_params, 0.5 * (e_a**2).sum(), st.lr_actor)
        return {"J": J.detach(), "e_c": e_c.detach(), "e_a": e_a.detach()}


def transition_cost(
    x_next: torch.Tensor, c0: float, delta: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Sliding variable ``s`` (Eq. 3) and utility ``U`` (Eq. 5) of a state."""
    s = sliding_surface(x_next, c0)
    return s, utility(s, delta.to(s.dtype))
