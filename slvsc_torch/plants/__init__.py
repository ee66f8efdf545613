"""Plants: batched, differentiable Euler-Lagrange systems (paper Eq. 1-2) and the cart-pole."""

from slvsc_torch.plants.base import EulerLagrangePlant
from slvsc_torch.plants.cartpole import THETA_LIMIT, Y_LIMIT, CartPole
from slvsc_torch.plants.integrators import INTEGRATORS, get_integrator
from slvsc_torch.plants.pendulum import Pendulum

PLANTS = {"cartpole": CartPole, "pendulum": Pendulum}

__all__ = [
    "INTEGRATORS",
    "PLANTS",
    "THETA_LIMIT",
    "Y_LIMIT",
    "CartPole",
    "EulerLagrangePlant",
    "Pendulum",
    "get_integrator",
]
