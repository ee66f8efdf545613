"""Fixed-step integrators for the zero-order-hold sampling of paper Eq. (7c).

Each integrator advances a state ``x = (q, q')`` (concatenated on the last axis, ``n`` generalized
coordinates) by one step ``h`` of ``x' = f(x)``, with the input held constant over the step. They are
pure tensor functions: any leading batch shape, dtype and device, differentiable by autograd.
"""

from __future__ import annotations

from collections.abc import Callable

import torch

VectorField = Callable[[torch.Tensor], torch.Tensor]
Integrator = Callable[[VectorField, torch.Tensor, float, int], torch.Tensor]


def euler(f: VectorField, x: torch.Tensor, h: float, n: int) -> torch.Tensor:
    """Explicit (forward) Euler: ``x + h f(x)``; Gymnasium's ``"euler"``."""
    return x + h * f(x)


def semi_implicit_euler(f: VectorField, x: torch.Tensor, h: float, n: int) -> torch.Tensor:
    """Semi-implicit (symplectic) Euler: velocities first, positions from the new velocities.

    Matches Gymnasium's ``"semi-implicit euler"`` kinematics integrator.
    """
    qd_new = x[..., n:] + h * f(x)[..., n:]
    q_new = x[..., :n] + h * qd_new
    return torch.cat((q_new, qd_new), dim=-1)


def rk4(f: VectorField, x: torch.Tensor, h: float, n: int) -> torch.Tensor:
    """Classical fourth-order Runge-Kutta."""
    k1 = f(x)
    k2 = f(x + 0.5 * h * k1)
    k3 = f(x + 0.5 * h * k2)
    k4 = f(x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


INTEGRATORS: dict[str, Integrator] = {
    "euler": euler,
    "semi_implicit": semi_implicit_euler,
    "rk4": rk4,
}


def get_integrator(name: str) -> Integrator:
    """Look up an integrator by name, with a one-line error listing the known names."""
    try:
        return INTEGRATORS[name]
    except KeyError:
        raise ValueError(f"integrator={name!r} is not known; allowed: {sorted(INTEGRATORS)}") from None
