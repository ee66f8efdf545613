"""What a learning rule is to the rest of the code: a pure step of a state of tensors.

A rule is a subclass of ``LearningRule`` built by ``hydra.utils.instantiate`` from the ``rule`` config
group (``conf/rule/*.yaml``: a ``_target_`` and the rule's own arguments) with the keyword arguments
``controller``, ``plant``, ``settings`` (``ADHDPSettings``: the config's learning fields), ``seed`` and
``dtype``. The trainer, the trials protocol and the runner only call what is declared here, so a new
rule is one module and one yaml, with no edit to them. ``ADHDP`` (``adhdp.py``) is the paper's rule;
``GrHDP`` (``grhdp.py``) adds He, Ni and Fu's reference network.

The state is a dict of tensors (a pytree: ``torch.compile`` and checkpoints take it whole) holding at
least ``x`` (plant states ``(N, 2n)``), ``step``, ``failures``, ``trial_steps`` (the current trial's
length), ``diverged`` and ``params`` (``{"critic": ..., "actor": ...}``, the weights the trainer
writes back into the controller); a rule adds what it needs (a buffer, a matrix, another model).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import torch

from slvsc_torch.control.controller import SelfLearningController
from slvsc_torch.plants.base import EulerLagrangePlant

State = dict  # {"x", "step", "failures", "trial_steps", "diverged", "params": {"critic", "actor"}, ...}


class LearningRule(ABC):
    """One sampling step of ``N`` learners: ``init_state()`` and ``step(state, learn)``."""

    # inputs a rule feeds the critic beyond the models' own (build_controller widens the critic by it)
    critic_extra_inputs: ClassVar[int] = 0
    controller: SelfLearningController  # the models; the trainer writes params["critic"/"actor"] back
    plant: EulerLagrangePlant
    device: torch.device
    # set by the trainer: eager steps may take data-dependent shortcuts (skip a draw, end a loop early)
    eager: bool = False

    @abstractmethod
    def init_state(self) -> State:
        """The state before the first step."""

    @abstractmethod
    def step(self, state: State, learn: bool = True) -> tuple[State, dict[str, torch.Tensor]]:
        """The state one sampling step on (a pure function: no tensor changed in place) and the step's
        record (``x`` reached, ``s``, ``U``, ``u``, ``failed``, ``J``, ``e_c``, ``e_a``: per learner)."""
