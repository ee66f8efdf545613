"""Sliding surface and utility, paper Eq. (3)-(6)."""

from __future__ import annotations

import torch


def sliding_surface(x: torch.Tensor, c0: float | torch.Tensor) -> torch.Tensor:
    """``s = c0 x1 + x2``, Eq. (3): one component per generalized coordinate.

    ``x = (x1, x2) = (q, q')`` is split in half on the last axis.
    """
    n = x.shape[-1] // 2
    return c0 * x[..., :n] + x[..., n:]


def utility(s: torch.Tensor, delta: torch.Tensor) -> torch.Tensor:
    """Utility ``U(s)``, Eq. (5): 0 when every ``|s_i| < delta_i``, else 1 (in ``s``'s dtype)."""
    inside = (s.abs() < delta).all(dim=-1)
    return (~inside).to(s.dtype)


def discounted_cost(U: torch.Tensor, gamma: float) -> torch.Tensor:
    """``J_0 = sum_i gamma^i U_i``, Eq. (6)-(7a), over the last axis (time) of a finite record."""
    powers = gamma ** torch.arange(U.shape[-1], dtype=U.dtype, device=U.device)
    return (U * powers).sum(-1)
