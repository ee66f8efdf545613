"""He, Ni and Fu's (2012) goal representation HDP (GrHDP), as their paper runs it (``rule=grhdp``).

A sibling of ``SiWang`` (``si_wang.py``) and ``ADHDP`` (``adhdp.py``), not a subclass: it shares Si and
Wang's small pure functions (the backward error, the stepwise step sizes, the networks' forward passes
and updates, the inner-cycle loop, the uniform weights) and writes its own step. Three networks of
bipolar sigmoid hidden units, no biases (Si and Wang's, whose criteria He, Ni and Fu keep), on the
reading ``z = x / scale``:

- reference: ``s = bsig(w_r2 . bsig(W_r1 [z, v]))`` in (-1, 1), the internal reinforcement signal;
- critic: ``J = w_c2 . bsig(W_c1 [z, s, v])``;
- action: ``v = bsig(w_a2 . bsig(W_a1 z))``; the plant gets ``F sign(v)`` (``v >= 0``: ``+F``), or the
  continuous ``F v`` with ``rule.output=continuous`` (their triple link's voltage: ``applied_force``).

He, Ni and Fu give no network sizes for the cart-pole: here 6 hidden units in each (Si and Wang's
cart-pole networks have 6), so reference 5-6-1, critic 6-6-1, action 4-6-1, on Si and Wang's input
scaling (``conf/published/grhdp_cartpole.yaml``); on their triple link theirs, critic 10-20-1,
action 8-14-1, reference 9-14-1, driven by the continuous ``F v``
(``conf/published/grhdp_triple_link_cartpole.yaml``). One sampling step of one learner:

1. the plant gets ``F sign(v)`` (or ``F v``) for the action network's ``v`` at the present reading, and
   steps ``tau``;
2. at the new reading: ``v``, ``s`` and ``J`` as above; ``r = -1`` past a failure limit, else 0;
3. the step size ``l`` of the ``k``-th step of the trial, for all three networks: 0.3, minus 0.05 every
   5 steps, 0.001 once below 0.01 (``stepwise_rate``: 0.3 falling by 0.05 every 5 steps to 0.001, in
   Si and Wang's code's form, restarting at each trial as theirs);
4. reference cycles while ``E_f = e_f^2 / 2 > T_r`` (at most ``N_r``), ``e_f = alpha J - (J_prev - r)``
   (their path 2): ``W_r <- W_r - l alpha e_f dJ/ds ds/dW_r``, the gradient through the critic's ``s``
   input, ``J`` and ``s`` recomputed after each; **at a failure too**, where ``r = -1`` is the one
   signal a binary reinforcement gives;
5. critic cycles while ``E_c = e_c^2 / 2 > T_c`` (at most ``N_c``), ``e_c = alpha J - (J_prev - s)``
   with the ``s`` the reference cycles left (path 3): ``W_c <- W_c - l alpha e_c dJ/dW_c``;
6. action cycles while ``E_a = J^2 / 2 > T_a`` (at most ``N_a``; ``U_c = 0``), path 1:
   ``W_a <- W_a - l J dJ/dv dv/dW_a``, through the critic's ``v`` input, ``s`` held;
7. no failure: ``J_prev = J`` and the trial goes on. A failure: the cycles above have run on the failed
   state; the trial ends and the plant restarts from a fresh start (``plant.init_half_width``: their
   theta within +/-0.1 deg and theta' within +/-0.5 deg/s, the cart at rest), the step size at 0.3,
   ``J_prev = J`` of the start.

``J(t-1)`` is a stored number in both errors (Si and Wang's form): the gradients run through ``J(t)``
only. Weights start uniform in [-1, 1] (Si and Wang's code; He, Ni and Fu do not say). Readings of
what the paper leaves open, each said here: the order of the three networks' cycles (reference,
critic, action: the critic learns against the ``s`` that has just seen this step's ``r``); the action
network's gradient through the critic's ``v`` input only, ``s`` held (their path 1 runs through the
critic); and no rescaling of weights, nor a redraw unless ``rule.redraw_count`` asks for Si and Wang's
code's (their code has both; He, Ni and Fu name neither). Noise (``noise.*``) is the library's: the
networks read the sensors, the plant gets the actuators' force.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar, cast

import torch

from slvsc_torch.closed_loop import NoiseDraw, closed_loop_step, where_rows
from slvsc_torch.control.actor import SiWangActor
from slvsc_torch.control.controller import SelfLearningController
from slvsc_torch.control.critic import SiWangCritic
from slvsc_torch.learning.adhdp import DEFAULT_SETTINGS, ADHDPSettings
from slvsc_torch.learning.rule import LearningRule, State
from slvsc_torch.learning.si_wang import (
    actor_cycle,
    actor_forward,
    applied_force,
    backward_bellman_error,
    check_ranges,
    critic_cycle,
    critic_forward,
    fresh_starts,
    inner_cycles,
    noise_levels,
    one_actuator,
    reading,
    redraw_due,
    settings_of,
    start_state,
    stepwise_rate,
    through_critic_cycle,
    uniform_weights,
)
from slvsc_torch.plants.base import EulerLagrangePlant

STREAM_REFERENCE = 300  # the reference network's uniform initial weights (slvsc_torch.rng; + 16 k per tensor)
STREAM_CRITIC = 700  # the critic's
STREAM_ACTOR = 800  # the action network's
S_COLUMN = -2  # the critic's input [z, s, v]: s is the last but one


@dataclass(frozen=True)
class GrHDPSettings:
    """The rule's settings (``rule.*``), at He, Ni and Fu's values."""

    alpha: float = 0.95  # discount: e = alpha J(t) - [J(t-1) - r(t)] (s(t) in the critic's)
    failure_reinforcement: float = -1.0  # r at a failure (0 otherwise)
    lr_initial: float = 0.3  # all three networks' step size at a trial's start
    lr_drop: float = 0.05  # subtracted every lr_every steps of the trial
    lr_every: int = 5
    lr_below: float = 0.01  # a step size below this is set to lr_floor
    lr_floor: float = 0.001
    critic_cycles: int = 80  # N_c: at most this many critic cycles per step
    critic_stop: float = 0.05  # T_c: they run while E_c > T_c
    actor_cycles: int = 100  # N_a
    actor_stop: float = 0.005  # T_a
    reference_cycles: int = 50  # N_r
    reference_stop: float = 0.05  # T_r
    init_range: float = 1.0  # weights drawn from U[-init_range, init_range]
    reference_hidden: int = 6  # the reference network's hidden units (the paper gives none)
    # Si and Wang's code's redraw, which He, Ni and Fu do not name: off (0) by default; with 5, all
    # three networks are drawn afresh when the last 6 trial lengths have 5 adjacent differences <= 5
    redraw_count: int = 0
    redraw_history: int = 6
    redraw_diff: int = 5
    output: str = "sign"  # the force: F sign(v) or F v ("continuous", their triple link; applied_force)

    def check(self) -> None:
        """One range rule per field, each a ``ConfigError`` line naming ``rule.<field>``; the bounds of
        ``SiWangSettings.check`` (step sizes at most 10, weights within +/-100, at most 10**4 cycles per
        step), and at most 1000 hidden units in the reference network (every learner keeps its
        ``6 x hidden`` weights)."""
        check_ranges(
            self,
            ("lr_initial", "lr_floor", "critic_stop", "actor_stop", "reference_stop", "init_range"),
            (("lr_every", 1, 10**6), ("critic_cycles", 0, 10**4), ("actor_cycles", 0, 10**4),
             ("reference_cycles", 0, 10**4), ("reference_hidden", 1, 1000), ("redraw_history", 2, 100),
             ("redraw_diff", 0, 10**9), ("redraw_count", 0, 99)),
        )  # fmt: skip


def settings_from(args: dict[str, Any]) -> GrHDPSettings:
    """``GrHDPSettings`` from the ``rule`` entry's own fields, range-checked: one ``ConfigError`` line
    naming the field."""
    return settings_of(GrHDPSettings, args, "grhdp")


def reference_forward(pr: dict, z: torch.Tensor, v: torch.Tensor):
    """``(s, h)``: the reference network's internal reinforcement ``(N, 1)`` at ``[z, v]`` and its hidden
    units ``(N, hidden)`` (the action network's form on one more input)."""
    return actor_forward(pr, torch.cat((z, v), -1))


def grhdp_critic_forward(pc: dict, z: torch.Tensor, s: torch.Tensor, v: torch.Tensor):
    """``(J, p)``: the critic at ``[z, s, v]``."""
    return critic_forward(pc, torch.cat((z, s), -1), v)


class GrHDP(LearningRule):
    """He, Ni and Fu's GrHDP on ``SiWangCritic`` (one input wider: ``s``), ``SiWangActor`` and its own
    reference network (the module docstring's step)."""

    critic_extra_inputs: ClassVar[int] = 1  # s: build_controller widens the critic by it
    check_arguments = staticmethod(settings_from)  # build.check runs it before any work
    SPEC_ARGS = tuple(f.name for f in dataclasses.fields(GrHDPSettings))  # its rule.* (in **args)

    def __init__(
        self,
        controller: SelfLearningController,
        plant: EulerLagrangePlant,
        settings: ADHDPSettings = DEFAULT_SETTINGS,
        *,
        seed: int = 0,
        dtype: torch.dtype = torch.float32,
        **args: Any,
    ) -> None:
        self.rule = settings_from(args)
        critic, actor = controller.critic, controller.actor
        if not isinstance(critic, SiWangCritic) or not isinstance(actor, SiWangActor):
            raise ValueError(
                "rule=grhdp needs critic.model SiWangCritic and actor.model SiWangActor "
                "(conf/rule/grhdp.yaml selects them)"
            )
        one_actuator("grhdp", plant, controller)
        scale = list(actor.hparams["scale"])
        if list(critic.hparams["scale"]) != [*scale, 1.0]:
            raise ValueError(
                "rule=grhdp takes one input scaling: critic.model.scale = actor.model.scale with 1.0 "
                f"appended for s (got {critic.hparams['scale']} and {scale})"
            )
        self.controller, self.plant, self.settings = controller, plant, settings
        self.seed, self.dtype = int(seed), dtype
        self.device = controller.device
        self.noise = settings.noise
        self.limits = plant.failure_limits_tensor(torch.zeros((), dtype=dtype, device=self.device))
        self.force = float(plant.input_limits[0])
        self.divisor = cast(torch.Tensor, actor.divisor)
        self.init_half_width = [float(w) for w in plant.init_half_width]

    # --- weights --------------------------------------------------------------------------------
    def reference_like(self) -> dict:
        """The reference network's weights' shapes: ``W1`` ``(N, hidden, state_dim + 1)``, ``w2``
        ``(N, 1, hidden)``."""
        n, h = self.controller.n_learners, self.rule.reference_hidden
        d = 2 * self.plant.n_coords + 1
        z = torch.zeros((), dtype=self.dtype, device=self.device)
        return {"W1": z.expand(n, h, d), "w2": z.expand(n, 1, h)}

    def forward(self, params: dict, z: torch.Tensor):
        """``(v, g, s, h, J, p)``: the three networks at the reading ``z``."""
        v, g = actor_forward(params["actor"], z)
        s, h = reference_forward(params["reference"], z, v)
        J, p = grhdp_critic_forward(params["critic"], z, s, v)
        return v, g, s, h, J, p

    def init_state(self) -> State:
        n = self.controller.n_learners
        dev = self.device
        zero = torch.zeros((), dtype=torch.long, device=dev)
        seed = torch.tensor(self.seed, dtype=torch.long, device=dev)
        ids = torch.arange(n, device=dev)
        like = self.controller.parameters_dict()
        first = torch.zeros(n, dtype=torch.long, device=dev)
        r = self.rule.init_range
        params = {
            "critic": uniform_weights(seed, ids, first, like["critic"], STREAM_CRITIC, r),
            "actor": uniform_weights(seed, ids, first, like["actor"], STREAM_ACTOR, r),
            "reference": uniform_weights(seed, ids, first, self.reference_like(), STREAM_REFERENCE, r),
        }
        x = fresh_starts(self.init_half_width, seed, zero, ids, self.dtype)
        level = noise_levels(self.noise, dev)
        J_prev = self.forward(params, reading(x, level, self.divisor, seed, ids, zero))[4]
        return cast(State, start_state(self, seed, ids, x, params, J_prev, level, self.rule.redraw_history))

    # --- the step --------------------------------------------------------------------------------
    def step(self, state: State, learn: bool = True) -> tuple[State, dict[str, torch.Tensor]]:
        """One sampling step of every learner (the module docstring's 1-7); a pure function."""
        st = self.rule
        s_ = cast(dict, state)
        params = {k: dict(v) for k, v in s_["params"].items()}
        pc, pa, pr = params["critic"], params["actor"], params["reference"]
        x, step, seed, ids, level = s_["x"], s_["step"], s_["seed"], s_["ids"], s_["hyper"]
        F = self.force

        def act(y):
            return applied_force(actor_forward(pa, y / self.divisor.to(y.dtype))[0], F, st.output)

        plant = self.plant if self.eager else self.plant.with_parameters(s_["plant"])
        t = closed_loop_step(plant, act, x, self.limits, NoiseDraw(level, seed, ids, step.expand_as(ids)))
        failed = t.failed
        x_next = where_rows(t.x_next.isfinite().all(-1), t.x_next, x)
        z = reading(x_next, level, self.divisor, seed, ids, step + 1)
        v, g, s, h, J, p = self.forward(params, z)
        r = torch.where(failed, st.failure_reinforcement, 0.0).to(J.dtype)
        J_prev = s_["J_prev"]
        e_f0 = backward_bellman_error(J, J_prev, r, st.alpha)
        e_c0 = backward_bellman_error(J, J_prev, s[:, 0], st.alpha)
        if learn:
            lr = stepwise_rate(s_["trial_steps"] + 1, st).to(J.dtype)
            pr, s, J, p = self.reference_cycles(pr, pc, z, v, s, h, J, p, J_prev, r, lr)
            pc, J, p = self.critic_cycles(pc, z, s, v, J, p, J_prev, lr)
            pa, v, J, p = self.actor_cycles(pa, pc, z, s, v, g, J, p, lr)
        new = dict(s_)
        new["params"] = {"critic": pc, "actor": pa, "reference": pr}
        new["step"] = next_step = step + 1
        new["failures"] = s_["failures"] + failed.long()
        length = s_["trial_steps"] + 1  # the trial's steps, the failing one included
        new["trial_steps"] = torch.where(failed, 0, length)
        history = s_["history"]
        new["history"] = torch.where(
            failed.unsqueeze(-1), torch.cat((history[:, 1:], length.unsqueeze(-1)), 1), history
        )
        if learn and st.redraw_count:
            redraw = failed & redraw_due(new["history"], st)
            reinits = s_["reinits"] + redraw.long()
            for kind, stream in (("critic", STREAM_CRITIC), ("actor", STREAM_ACTOR),
                                 ("reference", STREAM_REFERENCE)):  # fmt: skip
                fresh = uniform_weights(seed, ids, reinits, new["params"][kind], stream, st.init_range)
                new["params"][kind] = {
                    k: torch.where(redraw.view(-1, *[1] * (w.dim() - 1)), fresh[k], w)
                    for k, w in new["params"][kind].items()
                }
            new["reinits"] = reinits
        if self.eager and not bool(failed.any()):
            new["x"] = x_next
            new["J_prev"] = J
        else:
            start = fresh_starts(self.init_half_width, seed, next_step, ids, self.dtype)
            new["x"] = where_rows(failed, start, x_next)
            J_start = self.forward(
                new["params"], reading(new["x"], level, self.divisor, seed, ids, next_step)
            )[4]
            new["J_prev"] = torch.where(failed, J_start, J)
        return cast(State, new), {
            "x": x_next, "s": s, "U": -r, "u": t.u, "failed": failed, "J": J, "e_c": e_c0, "e_a": J.clone(),
            "e_f": e_f0, "v": v[:, 0],
        }  # fmt: skip

    def reference_cycles(self, pr, pc, z, v, s, h, J, p, J_prev, r, lr):
        """Path 2: while ``E_f > T_r``, at most ``N_r``; returns ``(pr, s, J, p)``."""
        st = self.rule
        inp = torch.cat((z, v), -1)

        def update(e_f, W1, w2, s, h, J, p):
            new = through_critic_cycle({"W1": W1, "w2": w2}, pc, inp, s, h, p, st.alpha * e_f, lr, S_COLUMN)
            s_new, h_new = reference_forward(new, z, v)
            return (new["W1"], new["w2"], s_new, h_new, *grhdp_critic_forward(pc, z, s_new, v))

        W1, w2, s, _, J, p = inner_cycles(
            lambda *c: backward_bellman_error(c[4], J_prev, r, st.alpha), update,
            (pr["W1"], pr["w2"], s, h, J, p), st.reference_stop, st.reference_cycles,
            torch.compiler.is_compiling(),
        )  # fmt: skip
        return {"W1": W1, "w2": w2}, s, J, p

    def critic_cycles(self, pc, z, s, v, J, p, J_prev, lr):
        """Path 3: while ``E_c > T_c``, at most ``N_c``, ``s`` the internal reinforcement; returns
        ``(pc, J, p)``."""
        st = self.rule
        zs = torch.cat((z, s), -1)

        def update(e_c, W1, w2, J, p):
            new = critic_cycle({"W1": W1, "w2": w2}, zs, v, p, e_c, lr, st.alpha)
            return (new["W1"], new["w2"], *critic_forward(new, zs, v))

        W1, w2, J, p = inner_cycles(
            lambda W1, w2, J, p: backward_bellman_error(J, J_prev, s[:, 0], st.alpha), update,
            (pc["W1"], pc["w2"], J, p), st.critic_stop, st.critic_cycles, torch.compiler.is_compiling(),
        )  # fmt: skip
        return {"W1": W1, "w2": w2}, J, p

    def actor_cycles(self, pa, pc, z, s, v, g, J, p, lr):
        """Path 1: while ``E_a = J^2 / 2 > T_a``, at most ``N_a``, ``s`` held; returns ``(pa, v, J, p)``."""
        st = self.rule

        def update(J, W1, w2, v, g, _, p):
            new = actor_cycle({"W1": W1, "w2": w2}, pc, z, v, g, p, J, lr)
            v_new, g_new = actor_forward(new, z)
            return (new["W1"], new["w2"], v_new, g_new, *grhdp_critic_forward(pc, z, s, v_new))

        W1, w2, v, _, J, p = inner_cycles(
            lambda *c: c[4], update, (pa["W1"], pa["w2"], v, g, J, p), st.actor_stop, st.actor_cycles,
            torch.compiler.is_compiling(),
        )  # fmt: skip
        return {"W1": W1, "w2": w2}, v, J, p
