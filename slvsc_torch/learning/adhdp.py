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

Options beyond the paper (each off by default, so the default is the paper's one-sample rule):

- ``replay > 0``: a per-learner ring buffer of the last ``replay`` transitions already seen; every
  critic and action cycle then applies Eq. (16)/(18) to the mean error over the current transition
  plus ``replay_batch - 1`` transitions drawn from that buffer (targets recomputed with the current
  weights). The paper updates on the current sample only; replay re-uses the same online data so
  that the short 30 s of plant time teaches more (Si and Wang 2001 iterate many cycles per step).
  The buffer is part of ``state_dict`` (so checkpoints resume exactly).
- ``actor_on_failure=False``: the action model is not updated on the step that fails. The paper is
  silent; updating there (the default, the literal reading) makes the action model follow a critic
  whose ``u`` dependence at the pre-failure state was just raised for the applied force, i.e. it
  blames the last action for a failure that was decided many steps earlier. docs/results.md measures
  it: updating there costs the default 2 points of success (0.949 against 0.969 on seed 100).
- ``actor_loss="J"``: ``E_a = J`` instead of ``J^2 / 2`` (Eq. 17); the gradient then no longer
  vanishes where the critic's estimate is near zero.
- ``critic_rule="rls"``: the critic weights of a critic linear in its weights (``J = Wc . phi(x, u)``,
  one weight tensor and a ``phi`` method) are set by recursive least-squares temporal differences
  (RLS-TD, Bradtke and Barto 1996) instead of the gradient step of Eq. (16). Per learner it keeps
  ``P ~ (sum_k phi_k (phi_k - gamma phi'_k)^T)^-1`` (float64, ``P_0 = rls_p0 I``) and after every
  transition makes ``Wc`` the least-squares fixed point of the Bellman error Eq. (15) over all
  transitions seen so far (with forgetting factor ``rls_forget``; 1 keeps them all). That is the point
  that infinitely many replayed Eq. (16) cycles would converge to, so the critic's objective is the
  paper's; it departs from the paper's one-gradient-step rule because 30 s of single-sample steps
  cannot fit the long-horizon (gamma near 1) values the cart loop needs. ``lr_critic`` and
  ``critic_cycles`` are not used; the action model still learns by Eq. (17)-(18) through this critic.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from slvsc_torch import rng
from slvsc_torch.control.controller import SelfLearningController
from slvsc_torch.control.surface import sliding_surface, utility

BELLMAN = ("semi_gradient", "residual")
ACTOR_LOSSES = ("half_square", "J")
CRITIC_RULES = ("sgd", "rls")


@dataclass
class ADHDPSettings:
    gamma: float = 0.95
    lr_critic: float = 0.03
    lr_actor: float = 0.03
    critic_cycles: int = 1
    actor_cycles: int = 1
    bellman: str = "semi_gradient"
    failure_cost: float | None = 20.0
    replay: int = 0
    replay_batch: int = 32
    replay_seed: int = 0
    actor_loss: str = "half_square"
    critic_rule: str = "sgd"
    rls_p0: float = 1.0
    rls_forget: float = 1.0
    actor_on_failure: bool = True


class ADHDP:
    """Batched online updates of Eq. (15)-(18) with per-learner divergence containment.

    A learner whose weights would become non-finite keeps its previous weights and is marked
    ``diverged``; it gets no further updates, and the other learners are untouched.
    """

    def __init__(self, controller: SelfLearningController, settings: ADHDPSettings) -> None:
        if settings.bellman not in BELLMAN:
            raise ValueError(f"bellman={settings.bellman!r} is not known; allowed: {list(BELLMAN)}")
        if settings.actor_loss not in ACTOR_LOSSES:
            raise ValueError(
                f"actor_loss={settings.actor_loss!r} is not known; allowed: {list(ACTOR_LOSSES)}"
            )
        if settings.replay < 0 or settings.replay_batch < 1:
            raise ValueError("replay must be >= 0 and replay_batch >= 1")
        if settings.critic_rule not in CRITIC_RULES:
            raise ValueError(
                f"critic_rule={settings.critic_rule!r} is not known; allowed: {list(CRITIC_RULES)}"
            )
        if settings.critic_rule == "rls":
            params = list(controller.critic.parameters())
            if not hasattr(controller.critic, "phi") or len(params) != 1:
                raise ValueError("critic_rule='rls' needs a critic linear in one weight tensor with phi()")
            if not (settings.rls_p0 > 0 and 0 < settings.rls_forget <= 1):
                raise ValueError("rls_p0 must be > 0 and rls_forget in (0, 1]")
        self.controller, self.settings = controller, settings
        device = controller.delta.device
        self.diverged = torch.zeros(controller.n_learners, dtype=torch.bool, device=device)
        self._buffer: dict[str, torch.Tensor] | None = None
        self._filled = 0
        self._writes = 0
        self._P: torch.Tensor | None = None  # RLS-TD inverse-correlation matrices, (N, F, F) float64

    def state_dict(self) -> dict:
        """Everything the rule carries between steps: divergence marks, RLS matrices, replay buffer."""
        state = {"diverged": self.diverged, "filled": self._filled, "writes": self._writes}
        if self._P is not None:
            state["P"] = self._P
        if self._buffer is not None:
            state["buffer"] = dict(self._buffer)
        return state

    def load_state_dict(self, state: dict) -> None:
        device = self.diverged.device
        self.diverged = state["diverged"].to(device)
        self._filled, self._writes = int(state.get("filled", 0)), int(state.get("writes", 0))
        self._P = state["P"].to(device) if "P" in state else None
        self._buffer = {k: v.to(device) for k, v in state["buffer"].items()} if "buffer" in state else None

    def _remember(self, x, u, x_next, U_next, failed) -> None:
        """Write the current transition (one per learner) into the ring buffer."""
        cap = self.settings.replay
        item = {"x": x, "u": u, "x_next": x_next, "U_next": U_next, "failed": failed}
        if self._buffer is None:
            self._buffer = {
                k: torch.zeros((v.shape[0], cap, *v.shape[1:]), dtype=v.dtype, device=v.device)
                for k, v in item.items()
            }
        slot = self._writes % cap
        for k, v in item.items():
            self._buffer[k][:, slot] = v
        self._writes += 1
        self._filled = min(self._filled + 1, cap)

    def _batch(self, x, u, x_next, U_next, failed, cycle: int):
        """The current transition plus ``replay_batch - 1`` replayed ones, shape ``(N, B, ...)``."""
        cur = (x.unsqueeze(1), u.unsqueeze(1), x_next.unsqueeze(1), U_next.unsqueeze(1), failed.unsqueeze(1))
        if self.settings.replay == 0 or self.settings.replay_batch == 1:
            return cur
        n, b = x.shape[0], self.settings.replay_batch - 1
        ids = torch.arange(n, device=x.device).view(n, 1)
        counter = (self._writes * 1024 + cycle) * 64 + torch.arange(b, device=x.device).view(1, b)
        draw = rng.uniform(self.settings.replay_seed, ids, counter, rng.STREAM_REPLAY, torch.float64)
        idx = (draw * self._filled).long().clamp_max(self._filled - 1)
        buf = self._buffer
        take = [
            torch.gather(
                buf[k], 1, idx.view(n, b, *([1] * (buf[k].dim() - 2))).expand(n, b, *buf[k].shape[2:])
            )
            for k in ("x", "u", "x_next", "U_next", "failed")
        ]
        return tuple(torch.cat((c, t), dim=1) for c, t in zip(cur, take, strict=True))

    def _sgd(
        self,
        params: list[torch.nn.Parameter],
        loss: torch.Tensor,
        lr: float,
        hold: torch.Tensor | None = None,
    ) -> None:
        """``W <- W - lr dE/dW`` per learner; learners where ``hold`` is set keep their weights."""
        grads = torch.autograd.grad(loss, params)
        with torch.no_grad():
            keep = (~self.diverged).to(params[0].dtype)
            new = [
                p - lr * g * keep.view(-1, *([1] * (p.dim() - 1))) for p, g in zip(params, grads, strict=True)
            ]
            finite = torch.stack([w.reshape(w.shape[0], -1).isfinite().all(1) for w in new]).all(0)
            if hold is not None:
                finite |= hold
            self.diverged |= ~finite
            frozen = self.diverged if hold is None else self.diverged | hold
            for p, w in zip(params, new, strict=True):
                p.copy_(torch.where(frozen.view(-1, *([1] * (p.dim() - 1))), p, w))

    def _phi(self, x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        ctrl = self.controller
        return ctrl.critic.phi(ctrl.observe(x, ctrl.critic.obs), u / ctrl.force_mag)

    def _rls_critic(self, x, u, x_next, U_next, failed) -> tuple[torch.Tensor, torch.Tensor]:
        """One RLS-TD step per learner (``critic_rule="rls"``); returns ``J`` and ``e_c`` (Eq. 15)."""
        ctrl, st = self.controller, self.settings
        (W,) = ctrl.critic.parameters()
        f = self._phi(x, u).double()
        with torch.no_grad():
            fn = self._phi(x_next, ctrl.act(x_next)).double()
            r = U_next.double()
            if st.failure_cost is not None:  # a failed trial: fixed target, no bootstrap
                fn = torch.where(failed.unsqueeze(-1), torch.zeros_like(fn), fn)
                r = torch.where(failed, torch.full_like(r, st.failure_cost), r)
            if self._P is None:
                eye = torch.eye(f.shape[-1], dtype=torch.float64, device=f.device)
                self._P = (st.rls_p0 * eye).repeat(f.shape[0], 1, 1)
            w = W.double()
            d = f - st.gamma * fn
            Pf = torch.bmm(self._P, f.unsqueeze(-1)).squeeze(-1)
            dP = torch.bmm(d.unsqueeze(1), self._P).squeeze(1)
            k = Pf / (st.rls_forget + (d * Pf).sum(-1, keepdim=True))
            e_c = (d * w).sum(-1) - r  # = J(x_n, u_n) - [U_{n+1} + gamma J(x_{n+1}, u_{n+1})]
            w_new = w - k * e_c.unsqueeze(-1)
            ok = ~self.diverged & w_new.isfinite().all(-1) & k.isfinite().all(-1)
            self.diverged |= ~ok
            k_ok = torch.where(ok.unsqueeze(-1), k, torch.zeros_like(k))
            # P <- (P - k (d^T P)) / forget, in place; a learner that is not ok keeps its P and Wc
            self._P.baddbmm_(k_ok.unsqueeze(-1), dP.unsqueeze(1), alpha=-1.0)
            if st.rls_forget != 1.0:
                self._P.div_(torch.where(ok, st.rls_forget, 1.0).to(k.dtype).view(-1, 1, 1))
            W.copy_(torch.where(ok.unsqueeze(-1), w_new, w).to(W.dtype))
            J = (f * w).sum(-1)
        return J.to(W.dtype), e_c.to(W.dtype)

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
        if st.replay > 0:
            self._remember(x, u, x_next, U_next, failed)
        critic_params = list(ctrl.critic.parameters())
        e_c = J = None
        for cycle in range(st.critic_cycles if st.critic_rule == "sgd" else 0):
            bx, bu, bxn, bU, bf = self._batch(x, u, x_next, U_next, failed, 2 * cycle)
            with torch.enable_grad():
                if st.bellman == "residual":
                    u_next = ctrl.act(bxn)
                    target = bU + st.gamma * ctrl.J(bxn, u_next)
                    if st.failure_cost is not None:
                        target = torch.where(bf, torch.full_like(target, st.failure_cost), target)
                else:
                    with torch.no_grad():
                        target = self.critic_targets(bxn, bU, bf)
                J = ctrl.J(bx, bu)
                e_c = J - target
                self._sgd(critic_params, 0.5 * (e_c**2).mean(1).sum(), st.lr_critic)
        if st.critic_rule == "rls":
            J, e_c = self._rls_critic(x, u, x_next, U_next, failed)
        else:
            J, e_c = J[:, 0], e_c[:, 0]
        e_a = torch.zeros_like(e_c)
        if ctrl.actor is not None:
            actor_params = list(ctrl.actor.parameters())
            for cycle in range(st.actor_cycles):
                bx = self._batch(x, u, x_next, U_next, failed, 2 * cycle + 1)[0]
                with torch.enable_grad():
                    J_a = ctrl.J(bx, ctrl.action(bx))
                    loss = J_a if st.actor_loss == "J" else 0.5 * J_a**2
                    hold = None if st.actor_on_failure else failed
                    self._sgd(actor_params, loss.mean(1).sum(), st.lr_actor, hold)
                e_a = J_a[:, 0]
        return {"J": J.detach(), "e_c": e_c.detach(), "e_a": e_a.detach()}


def transition_cost(
    x_next: torch.Tensor, c0: float, delta: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Sliding variable ``s`` (Eq. 3) and utility ``U`` (Eq. 5) of a state."""
    s = sliding_surface(x_next, c0)
    return s, utility(s, delta.to(s.dtype))
