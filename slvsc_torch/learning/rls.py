"""Recursive least-squares temporal differences for a critic linear in its weights
(``critic.rule=rls``; Bradtke and Barto 1996), instead of the gradient step of Eq. (16).

After every transition the weights ``Wc`` of ``J = Wc . phi(x, u)`` are the least-squares fixed point
of the Bellman error Eq. (15) over every transition seen, with forgetting factor ``forget``; a matrix
``P`` per learner (float64) carries the inverse of the accumulated ``phi (phi - gamma phi')^T``. No
autograd path produces ``P``, so this is a rule of its own, not a gradient step; the action model
still learns by Eq. (17)-(18) through the critic it sets. ``ADHDP`` calls ``rls_td_step``.
"""

from __future__ import annotations

import torch


def initial_P(n: int, n_features: int, p0: float, device: torch.device) -> torch.Tensor:
    """``p0 I`` for each learner, ``(N, F, F)`` float64."""
    return (p0 * torch.eye(n_features, dtype=torch.float64, device=device)).repeat(n, 1, 1)


def rls_td_step(
    W: torch.Tensor,
    P: torch.Tensor,
    diverged: torch.Tensor,
    f: torch.Tensor,
    f_next: torch.Tensor,
    U_next: torch.Tensor,
    failed: torch.Tensor,
    gamma: torch.Tensor,
    failure_cost: torch.Tensor | None,
    forget: float,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """One RLS-TD step per learner on the transition with features ``f = phi(x_n, u_n)`` and
    ``f_next = phi(x_{n+1}, u_{n+1})``; a failed step (with ``failure_cost``) has the fixed target and
    no bootstrap. Returns ``W``, ``P``, ``diverged`` (a learner whose gain or weights would not be
    finite keeps both and is marked), ``J = W . f`` and ``e_c`` (Eq. 15), before the update."""
    f, fn, r = f.double(), f_next.double(), U_next.double()
    if failure_cost is not None:  # a failed trial: fixed target, no bootstrap
        fn = torch.where(failed.unsqueeze(-1), torch.zeros_like(fn), fn)
        r = torch.where(failed, failure_cost.expand_as(r), r)
    w = W.double()
    d = f - gamma * fn
    Pf = torch.bmm(P, f.unsqueeze(-1)).squeeze(-1)
    dP = torch.bmm(d.unsqueeze(1), P).squeeze(1)
    k = Pf / (forget + (d * Pf).sum(-1, keepdim=True))
    e_c = (d * w).sum(-1) - r  # = J(x_n, u_n) - [U_{n+1} + gamma J(x_{n+1}, u_{n+1})]
    w_new = w - k * e_c.unsqueeze(-1)
    ok = ~diverged & w_new.isfinite().all(-1) & k.isfinite().all(-1)
    k_ok = torch.where(ok.unsqueeze(-1), k, torch.zeros_like(k))
    P = torch.baddbmm(P, k_ok.unsqueeze(-1), dP.unsqueeze(1), alpha=-1.0)
    if forget != 1.0:
        P = P / torch.where(ok, forget, 1.0).to(k.dtype).view(-1, 1, 1)
    W_new = torch.where(ok.unsqueeze(-1), w_new, w).to(W.dtype)
    J = (f * w).sum(-1)
    return W_new, P, diverged | ~ok, J.to(W.dtype), e_c.to(W.dtype)
