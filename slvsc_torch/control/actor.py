"""Action models ``u(x; Wa)`` of Section 4.2, batched over learners.

They output a pre-activation ``v``; the output map (``omega.py``) turns it into a force in Omega.
"""

from __future__ import annotations

import torch
from torch import nn

from slvsc_torch.control.batched import BatchedMLP, LearnerModule, per_learner
from slvsc_torch.control.features import RBFGrid


class LinearActor(LearnerModule):
    """Linear in its weights: ``v = Wa . psi(z)`` with the critic's kind of RBF features of ``z``."""

    obs = "s"

    def __init__(self, n_learners: int, dim: int, centers: int = 7, span: float = 3.0) -> None:
        super().__init__(n_learners, dim=dim, centers=centers, span=span)
        self.features = RBFGrid(dim, centers, span)
        self.W = nn.Parameter(torch.zeros(n_learners, self.features.n_features))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        psi = self.features(obs)
        return (psi * per_learner(self.W, psi)).sum(-1)


class RawLinearActor(LearnerModule):
    """The paper's literal reading: ``v = Wa . [x, 1]``."""

    obs = "x"

    def __init__(self, n_learners: int, state_dim: int) -> None:
        super().__init__(n_learners, state_dim=state_dim)
        self.W = nn.Parameter(torch.zeros(n_learners, state_dim + 1))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        phi = torch.cat((obs, torch.ones_like(obs[..., :1])), dim=-1)
        return (phi * per_learner(self.W, phi)).sum(-1)


class SurfaceActor(LearnerModule):
    """Linear in the sliding variables: ``v = Wa . s/delta``, so ``u = F sign(Wa . s/delta)``.

    This is classical sliding-mode switching on a learned combination of the per-coordinate surfaces
    of Eq. (3); with no bias term the law is odd, like the plant (``x -> -x`` maps ``u -> -u``).
    """

    obs = "s"

    def __init__(self, n_learners: int, dim: int) -> None:
        super().__init__(n_learners, dim=dim)
        self.W = nn.Parameter(torch.zeros(n_learners, dim))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return (obs * per_learner(self.W, obs)).sum(-1)


class MLPActor(LearnerModule):
    """A one-hidden-layer tanh network on ``z`` (the nonlinear option)."""

    obs = "s"

    def __init__(self, n_learners: int, dim: int, hidden: int = 6) -> None:
        super().__init__(n_learners, dim=dim, hidden=hidden)
        self.net = BatchedMLP(n_learners, dim, hidden)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs)


ACTORS = {
    "linear": LinearActor,
    "surface": SurfaceActor,
    "raw": RawLinearActor,
    "mlp": MLPActor,
    "greedy": None,
}


def build_actor(name: str, n_learners: int, n_coords: int, **kwargs) -> LearnerModule | None:
    """Action model by name; ``"greedy"`` has none (actions from ``argmin_u J``, Eq. 14)."""
    if name == "linear":
        return LinearActor(n_learners, n_coords, kwargs["centers"], kwargs["span"])
    if name == "surface":
        return SurfaceActor(n_learners, n_coords)
    if name == "raw":
        return RawLinearActor(n_learners, 2 * n_coords)
    if name == "mlp":
        return MLPActor(n_learners, n_coords, kwargs["hidden"])
    if name == "greedy":
        return None
    raise ValueError(f"actor={name!r} is not known; allowed: {sorted(ACTORS)}")
