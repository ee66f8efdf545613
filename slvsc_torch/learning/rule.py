"""What a learning rule is to the rest of the code: a pure step of a state of tensors.

A rule is a subclass of ``LearningRule`` built by ``hydra.utils.instantiate`` from the ``rule`` config
group (``conf/rule/*.yaml``: a ``_target_`` and the rule's own arguments) with the keyword arguments
``controller``, ``plant``, ``settings`` (``ADHDPSettings``: the config's learning fields), ``seed`` and
``dtype``. The trainer, the trials protocol and the runner only call what is declared here, so a new
rule is one module and one yaml, with no edit to them. ``ADHDP`` (``adhdp.py``) is the paper's rule;
``SiWang`` (``si_wang.py``) Si and Wang's direct HDP and ``GrHDP`` (``grhdp.py``) He, Ni and Fu's
three-network rule, as they ran them.

The state is a dict of tensors (a pytree: ``torch.compile`` and checkpoints take it whole), typed by
``State``: the trainer and the trials protocol read ``x``, ``step``, ``failures``, ``trial_steps`` and
``diverged``, and write ``params["critic"]`` and ``params["actor"]`` back into the controller; a rule
adds what it needs (another model's weights, its own memory). Every entry but the ``SHARED`` ones
holds the learners on its first axis, and a step treats each learner apart from the others (its
random draws hash its number, ``ids``), so the trainer may step the learners in blocks.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar, TypedDict

import torch

from slvsc_torch.control.controller import SelfLearningController
from slvsc_torch.plants.base import EulerLagrangePlant

# the state's entries that every learner shares; all others have the learners on their first axis
SHARED = frozenset({"seed", "hyper", "plant", "step"})


class State(TypedDict, total=False):
    """The learning state's entries (a dict at run time, so ``torch.compile`` and checkpoints take it as
    a pytree). The first ten every rule keeps; the rest belong to one option. A rule with more to keep
    puts it in ``params`` (a model's weights, as GrHDP's ``reference``) or ``hyper`` (a float setting),
    or declares a subclass of this with its own keys."""

    seed: torch.Tensor  # 0-dim: every random draw is a hash of it (slvsc_torch.rng)
    hyper: dict[str, torch.Tensor]  # the float settings, 0-dim float64 (one graph for every value)
    plant: dict[str, torch.Tensor]  # the plant's physical parameters, likewise
    ids: torch.Tensor  # (N,) long: each learner's number, which its random draws hash
    x: torch.Tensor  # (N, 2n) plant states
    step: torch.Tensor  # 0-dim: sampling steps so far
    failures: torch.Tensor  # (N,) failed trials so far
    trial_steps: torch.Tensor  # (N,) the current trial's length
    diverged: torch.Tensor  # (N,) bool: weights held after a non-finite update
    params: dict[str, dict[str, torch.Tensor]]  # {"critic": ..., "actor": ...} (and a rule's own)
    reinits: torch.Tensor  # rule=si_wang (learning/si_wang.py): (N,) weight redraws so far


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
        record (``x`` reached, ``s``, ``U``, ``u``, ``failed``, ``J``, ``e_c``, ``e_a``: per learner,
        learners first)."""
