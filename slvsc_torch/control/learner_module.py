"""Modules that hold one independent set of weights per learner (leading axis ``N``).

Inputs carry the learner axis first, ``(N, *batch, features)``; every weight tensor is ``(N, ...)``.
Summing per-learner losses and taking one autograd gradient therefore gives each learner exactly its
own gradient, so N learners train in one tensor program with no Python loop over them.
"""

from __future__ import annotations

import functools
import warnings
from typing import Any

import torch
from torch import nn

from slvsc_torch import rng


def per_learner(w: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    """View ``w`` of shape ``(N, *rest)`` so that it broadcasts against ``like`` ``(N, *batch, ...)``."""
    extra = max(like.dim() - w.dim(), 0)
    return w.view(w.shape[0], *([1] * extra), *w.shape[1:])


def normal_weights(seed, learner_ids, like, stream, std, first=0, dtype=torch.float32) -> torch.Tensor:
    """Weights shaped like ``like`` (learners first) from N(0, std^2): learner ``i``'s are the counters
    ``first + 0 .. n - 1`` of its stream (``first`` per learner, shape ``(N, 1)``, for a later draw),
    drawn in ``dtype`` and cast to ``like``'s."""
    n_per = like[0].numel()
    counter = first + torch.arange(n_per, device=like.device).view(1, -1)
    draw = rng.normal(seed, learner_ids.view(-1, 1).to(like.device), counter, stream, dtype)
    return (std * draw).view(like.shape).to(like.dtype)


class LearnerModule(nn.Module):
    """Base for batched-over-learners models: per-learner initialization and selection."""

    obs: str  # what the model sees, set by each model class: "s", "xn" or "x" (see the controller's observe)
    # an action model linear in z = s/delta names its weights Wa (N, m, n) here, so that it can start
    # at the bump test's decoupling law (actor.start=bump, build.actor_start); None: it cannot
    law: str | None = None

    def __init__(self, n_learners: int, **hparams) -> None:
        super().__init__()
        self.n_learners = int(n_learners)
        self.hparams = dict(hparams)

    def init_parameters(self, seed: int, learner_ids: torch.Tensor, stream: int, std: float) -> None:
        """Draw every weight from N(0, std^2) with the counter-based RNG.

        Learner ``i``'s initial weights depend only on ``(seed, i)``, not on how many learners run.
        """
        with torch.no_grad():
            for k, (_, p) in enumerate(sorted(self.named_parameters())):
                p.copy_(normal_weights(seed, learner_ids, p, stream + 16 * k, std))

    def select(self, learners: torch.Tensor | list[int]) -> LearnerModule:
        """A copy holding only the given learners' weights (in that order), same dtype and device."""
        idx = torch.as_tensor(learners, dtype=torch.long)
        new = type(self)(len(idx), **self.hparams)
        ref = next(self.parameters(), None)
        if ref is not None:
            new = new.to(device=ref.device, dtype=ref.dtype)
        new.load_state_dict({k: v[idx.to(v.device)].clone() for k, v in self.state_dict().items()})
        return new


class BatchedMLP(LearnerModule):
    """One hidden tanh layer per learner: ``w2 . tanh(W1 z + b1) + b2``.

    ``out_dim=None`` gives a scalar output ``(N, *batch)`` (a critic); an integer gives
    ``(N, *batch, out_dim)`` (an action model with one output per actuator). ``bias=False`` drops
    ``b1`` and ``b2``: the network is then odd in ``z``.
    """

    b1: nn.Parameter | None
    b2: nn.Parameter | None

    def __init__(
        self, n_learners: int, in_dim: int, hidden: int, out_dim: int | None = None, bias: bool = True
    ) -> None:
        super().__init__(n_learners, in_dim=in_dim, hidden=hidden, out_dim=out_dim, bias=bias)
        self.out_dim = out_dim
        out = () if out_dim is None else (out_dim,)
        bias_of = lambda *shape: nn.Parameter(torch.zeros(n_learners, *shape)) if bias else None  # noqa: E731
        self.W1 = nn.Parameter(torch.zeros(n_learners, hidden, in_dim))
        self.register_parameter("b1", bias_of(hidden))
        self.w2 = nn.Parameter(torch.zeros(n_learners, *out, hidden))
        self.register_parameter("b2", bias_of(*out))

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        pre = torch.einsum("n...i,nhi->n...h", z, self.W1)
        if self.b1 is not None:
            pre = pre + per_learner(self.b1, z)
        h = torch.tanh(pre)
        if self.out_dim is None:
            out = (h * per_learner(self.w2, z)).sum(-1)
            return out if self.b2 is None else out + per_learner(self.b2, z[..., 0])
        h = h.unsqueeze(-2)
        out = (h * per_learner(self.w2, h)).sum(-1)
        return out if self.b2 is None else out + per_learner(self.b2, z)


def model_sizes(plant, extra_inputs: int = 0) -> dict[str, int]:
    """What a model may ask for by name: n coordinates, the 2n states, m actuators; a critic whose rule
    feeds it ``extra_inputs`` more (``LearningRule.critic_extra_inputs``) sees that many more."""
    n = plant.n_coords
    return {"dim": n + extra_inputs, "state_dim": 2 * n + extra_inputs, "n_inputs": plant.n_inputs}


def renamed(old: str, new: str, base: Any) -> Any:
    """``old``, kept for one release as ``new`` (configs and checkpoints that name it still load), with
    a one-line warning when built."""

    @functools.wraps(base.__init__)  # the same signature: the config passes the sizes it names
    def __init__(self, *args, **kwargs):
        warnings.warn(
            f"{old} is now {new}; the old name goes in the next release", FutureWarning, stacklevel=2
        )
        base.__init__(self, *args, **kwargs)

    # the base class's module, so that a checkpoint of the old name names a class that imports
    body = {"__init__": __init__, "__doc__": f"Deprecated: ``{new}``.", "__module__": base.__module__}
    return type(old, (base,), body)
