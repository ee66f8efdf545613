"""The output map of the action model into the feasible set Omega, Section 5.2.

Section 5.2 clamps the action network's output ``v`` to ``+F`` when ``v >= 0`` and ``-F`` when
``v < 0``. That map has zero derivative almost everywhere, so Eq. (18)'s factor ``du/dWa`` would
vanish; the paper does not say how it trained through it. We use a straight-through estimator: the
forward value is the bang-bang force, the backward pass uses the derivative of a smooth surrogate
(``F tanh(v)`` by default, or ``F v``). ``output="tanh"`` instead emits the continuous ``F tanh(v)``
(outside Omega; an option for comparison).
"""

from __future__ import annotations

import torch

OUTPUTS = ("bang_bang", "tanh")
GRADIENTS = ("tanh", "identity")


class OutputMap:
    """``v -> u`` in Omega = ``{-F, +F}`` with a straight-through gradient."""

    def __init__(self, force_mag: float, output: str = "bang_bang", gradient: str = "tanh") -> None:
        if output not in OUTPUTS:
            raise ValueError(f"actor.output={output!r} is not known; allowed: {list(OUTPUTS)}")
        if gradient not in GRADIENTS:
            raise ValueError(f"actor.gradient={gradient!r} is not known; allowed: {list(GRADIENTS)}")
        self.force_mag, self.output, self.gradient = float(force_mag), output, gradient

    def elements(self, like: torch.Tensor) -> torch.Tensor:
        """The finite set Omega as a tensor ``(-F, +F)``."""
        return torch.tensor([-self.force_mag, self.force_mag], dtype=like.dtype, device=like.device)

    def hard(self, v: torch.Tensor) -> torch.Tensor:
        """The force actually applied, no gradient: Section 5.2's clamp (or ``F tanh v``)."""
        if self.output == "tanh":
            return self.force_mag * torch.tanh(v)
        return torch.where(v >= 0, self.force_mag, -self.force_mag).to(v.dtype)

    def __call__(self, v: torch.Tensor) -> torch.Tensor:
        """The applied force, with the surrogate's gradient (straight-through)."""
        soft = self.force_mag * (torch.tanh(v) if self.gradient == "tanh" else v)
        if self.output == "tanh":
            return self.force_mag * torch.tanh(v)
        return self.hard(v).detach() + soft - soft.detach()
