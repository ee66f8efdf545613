"""Plants: batched, differentiable Euler-Lagrange systems (paper Eq. 1-2): the cart-pole, the pendulum,
the two-link arm, the acrobot and the triple-link inverted pendulum on a cart."""

from slvsc_torch.plants.acrobot import Acrobot
from slvsc_torch.plants.base import EulerLagrangePlant
from slvsc_torch.plants.cartpole import THETA_LIMIT, Y_LIMIT, CartPole
from slvsc_torch.plants.integrators import INTEGRATORS, get_integrator
from slvsc_torch.plants.pendulum import Pendulum
from slvsc_torch.plants.triple_link_cartpole import TripleLinkCartPole
from slvsc_torch.plants.two_link_arm import TwoLinkArm

PLANTS = {
    "acrobot": Acrobot,
    "cartpole": CartPole,
    "pendulum": Pendulum,
    "triple_link_cartpole": TripleLinkCartPole,
    "two_link_arm": TwoLinkArm,
}

__all__ = [
    "Acrobot",
    "INTEGRATORS",
    "PLANTS",
    "THETA_LIMIT",
    "Y_LIMIT",
    "CartPole",
    "EulerLagrangePlant",
    "Pendulum",
    "TripleLinkCartPole",
    "TwoLinkArm",
    "get_integrator",
]
