"""Many independent learners, each with its own plant, learning online (Section 4.2 and 5.2).

The trainer owns the learning state and advances it with ``ADHDP.step``, eagerly or compiled whole
with ``torch.compile(fullgraph=True)``. It knows nothing about Hydra, TensorBoard or files; the
scripts wire those to it.
"""

from __future__ import annotations

import time

import torch

from slvsc_torch.compiling import compile_step
from slvsc_torch.learning.adhdp import ADHDP


class Trainer:
    """``N`` learners stepping their own plants and learning at every sampling step.

    ``compile=True`` runs the step through ``torch.compile(fullgraph=True, dynamic=False)``: one
    graph per (learn or not) and shape, compiled on the first call (its time is ``compile_s``);
    inductor's on-disk cache makes later runs of the same shape compile in seconds. Each step gives
    the eager step's numbers to round-off (tests/test_engine.py); over many float32 steps a rounding
    difference can flip a bang-bang decision, so a compiled run and an eager run of the same seed
    agree in their statistics, not bit for bit (each is bit-for-bit reproducible, and so is a run
    resumed with the same ``compile``).
    """

    def __init__(self, rule: ADHDP, compile: bool = False) -> None:
        self.rule = rule
        self.controller = rule.controller
        self.compiled = bool(compile)
        self.state = rule.init_state()
        self.compile_s = 0.0
        self._fns: dict[bool, object] = {}
        rule.eager = not self.compiled

    # --- views of the state -----------------------------------------------------------------------
    @property
    def x(self) -> torch.Tensor:
        return self.state["x"]

    @property
    def step_count(self) -> int:
        return int(self.state["step"])

    @property
    def failures(self) -> torch.Tensor:
        return self.state["failures"]

    @property
    def diverged(self) -> torch.Tensor:
        return self.state["diverged"]

    # --- stepping ---------------------------------------------------------------------------------
    def _fn(self, learn: bool):
        fn = self._fns.get(learn)
        if fn is None:
            step = self.rule.step
            if self.compiled:
                fn = compile_step(lambda s: step(s, learn))
                t0 = time.perf_counter()
                fn(self.state)  # compile now, result discarded: the step is pure
                self.compile_s += time.perf_counter() - t0
            else:
                fn = lambda s: step(s, learn)  # noqa: E731
            self._fns[learn] = fn
        return fn

    def warm_up(self, learn: bool = True) -> None:
        """Compile the step now (a no-op when eager), so that timing starts after it."""
        self._fn(learn)

    def learn_step(self, record: bool = False, learn: bool = True) -> dict[str, torch.Tensor] | None:
        """One sampling step for every learner; returns the step's record when ``record``."""
        self.state, out = self._fn(learn)(self.state)
        return out if record else None

    def write_back(self):
        """Copy the learned weights into ``controller`` (for freezing, evaluation and checkpoints)."""
        with torch.no_grad():
            for kind, module in (("critic", self.controller.critic), ("actor", self.controller.actor)):
                for name, p in ({} if module is None else dict(module.named_parameters())).items():
                    p.copy_(self.state["params"][kind][name])
        return self.controller

    def state_dict(self) -> dict:
        return {k: v for k, v in self.state.items()}

    def load_state_dict(self, state: dict) -> None:
        """Continue from a ``state_dict``; the keys and shapes must be those of this trainer's state."""
        device = self.rule.device

        def move(ref, new, key):
            if isinstance(ref, dict):
                if set(ref) != set(new):
                    raise KeyError(f"{key}: expected entries {sorted(ref)}, found {sorted(new)}")
                return {k: move(ref[k], new[k], f"{key}.{k}") for k in ref}
            if tuple(ref.shape) != tuple(new.shape):
                raise RuntimeError(f"{key}: shape {tuple(new.shape)} where {tuple(ref.shape)} is expected")
            return new.to(device=device, dtype=ref.dtype)

        self.state = move(self.state, state, "state")
        self.write_back()
