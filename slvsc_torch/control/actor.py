"""Action models ``u(x; Wa)`` of Section 4.2, batched over learners.

They output a pre-activation ``v`` of shape ``(..., m)``, one per actuator; the output map
(``output_map.py``) turns it into forces in Omega. Constructor arguments are the model's whole description
(a checkpoint stores them beside the weights); ``n_learners`` comes first.
"""

from __future__ import annotations

import torch
from torch import nn

from slvsc_torch.control.critic import bipolar_sigmoid, state_scale
from slvsc_torch.control.features import CENTERS, SPAN, RBFGrid
from slvsc_torch.control.learner_module import BatchedMLP, LearnerModule, per_learner, renamed


def linear_out(phi: torch.Tensor, W: torch.Tensor) -> torch.Tensor:
    """``v_i = W_i . phi`` per actuator: ``phi (N, *batch, K)``, ``W (N, m, K)`` -> ``(N, *batch, m)``."""
    return (phi.unsqueeze(-2) * per_learner(W, phi.unsqueeze(-2))).sum(-1)


class RBFActor(LearnerModule):
    """Linear in its weights: ``v_i = Wa_i . psi(z)`` with the critic's kind of RBF features of ``z``."""

    obs = "s"

    def __init__(
        self, n_learners: int, dim: int, n_inputs: int = 1, centers: int = CENTERS, span: float = SPAN
    ) -> None:
        super().__init__(n_learners, dim=dim, n_inputs=n_inputs, centers=centers, span=span)
        self.features = RBFGrid(dim, centers, span)
        self.W = nn.Parameter(torch.zeros(n_learners, n_inputs, self.features.n_features))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return linear_out(self.features(obs), self.W)


class RawLinearActor(LearnerModule):
    """The paper's literal reading: ``v_i = Wa_i . [x, 1]``."""

    obs = "x"

    def __init__(self, n_learners: int, state_dim: int, n_inputs: int = 1) -> None:
        super().__init__(n_learners, state_dim=state_dim, n_inputs=n_inputs)
        self.W = nn.Parameter(torch.zeros(n_learners, n_inputs, state_dim + 1))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return linear_out(torch.cat((obs, torch.ones_like(obs[..., :1])), dim=-1), self.W)


class SurfaceActor(LearnerModule):
    """Linear in the sliding variables: ``v_i = Wa_i . s/delta``, so ``u_i = F_i sign(Wa_i . s/delta)``.

    This is classical sliding-mode switching on a learned combination of the per-coordinate surfaces
    of Eq. (3), one switching law per actuator; with no bias term the law is odd, like the plant
    (``x -> -x`` maps ``u -> -u``).
    """

    obs = "s"
    law = "W"

    def __init__(self, n_learners: int, dim: int, n_inputs: int = 1) -> None:
        super().__init__(n_learners, dim=dim, n_inputs=n_inputs)
        self.W = nn.Parameter(torch.zeros(n_learners, n_inputs, dim))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return linear_out(obs, self.W)


class MLPActor(LearnerModule):
    """A one-hidden-layer tanh network on ``z`` (the nonlinear option).

    ``bias=False`` makes the network odd in ``z``, like the plant (``x -> -x`` maps ``u -> -u``) and
    ``SurfaceActor``; ``skip=True`` adds ``SurfaceActor``'s linear term, ``v = Wa . z + MLP(z)``,
    which starts where ``SurfaceActor``'s does (``actor.start``).
    """

    obs = "s"
    law = "W"  # None without skip

    def __init__(
        self,
        n_learners: int,
        dim: int,
        n_inputs: int = 1,
        hidden: int = 6,
        bias: bool = True,
        skip: bool = False,
    ) -> None:
        super().__init__(n_learners, dim=dim, n_inputs=n_inputs, hidden=hidden, bias=bias, skip=skip)
        self.net = BatchedMLP(n_learners, dim, hidden, out_dim=n_inputs, bias=bias)
        self.W = nn.Parameter(torch.zeros(n_learners, n_inputs, dim)) if skip else None

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        v = self.net(obs)
        return v if self.W is None else v + linear_out(obs, self.W)


class SiWangActor(LearnerModule):
    """Si and Wang's (2001) action network: ``v = bsig(w2 . bsig(W1 x / scale))``, no biases.

    The raw state divided component-wise by ``scale`` (the plant's state order), one hidden layer of
    ``hidden`` bipolar sigmoid units and a bipolar sigmoid output ``v`` in (-1, 1) per actuator
    (4-6-1 on the cart-pole); the output map turns ``v`` into ``+/-F``. ``W1`` is
    ``(N, hidden, state_dim)``, ``w2`` is ``(N, m, hidden)``.
    """

    obs = "x"
    divisor: torch.Tensor

    def __init__(
        self,
        n_learners: int,
        state_dim: int,
        n_inputs: int = 1,
        hidden: int = 6,
        scale: list[float] | None = None,
    ) -> None:
        values = state_scale(scale, state_dim)
        super().__init__(n_learners, state_dim=state_dim, n_inputs=n_inputs, hidden=hidden, scale=values)
        self.register_buffer("divisor", torch.tensor(values, dtype=torch.float64), persistent=False)
        self.W1 = nn.Parameter(torch.zeros(n_learners, hidden, state_dim))
        self.w2 = nn.Parameter(torch.zeros(n_learners, n_inputs, hidden))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        z = obs / self.divisor.to(obs.dtype)
        h = bipolar_sigmoid(torch.einsum("n...i,nhi->n...h", z, self.W1))
        return bipolar_sigmoid(linear_out(h, self.w2))


# conf/actor/linear.yaml builds the new name; checkpoints that name the old one still load
LinearActor = renamed("LinearActor", "RBFActor (actor=linear)", RBFActor)

ACTORS = {
    "linear": RBFActor,
    "surface": SurfaceActor,
    "raw": RawLinearActor,
    "mlp": MLPActor,
    "si_wang": SiWangActor,
}
