"""Si and Wang's (2001) direct HDP, as the Si lab's own MATLAB cart-pole code runs it (``rule=si_wang``).

A sibling of ``ADHDP`` (``adhdp.py``), not a subclass: it shares the closed loop (``closed_loop_step``),
the noise (``noise.measure``) and the inner-cycle loop (``compiling.loop``), and writes its own step,
read line by line
from the Si lab's code (dated October 2002; its header says it generated the paper's cart-pole data;
docs/literature.md and ../shared/ANCHORS.md list what it does). One sampling step of one learner:

1. the plant gets ``F sign(v)`` (``v >= 0``: ``+F``) for the action network's continuous output ``v`` at
   the present reading (``F v`` with ``rule.output=continuous``: ``applied_force``), and steps ``tau``;
2. at the new reading ``z = x / scale``: ``v = bsig(w_a2 . bsig(W_a1 z))`` and ``J = w_c2 .
   bsig(W_c1 [z, v])`` (``bsig(q) = (1 - e^-q) / (1 + e^-q)``), ``r = -1`` past a failure limit, else 0;
3. the step size ``l`` of the ``k``-th step of the trial: 0.3, minus 0.05 every 5 steps, set to 0.005
   once below 0.01 (``stepwise_rate``), for both networks;
4. critic cycles while ``E_c = e_c^2 / 2 > 0.05`` (at most 51: the code's ``cyc <= Ncrit``), with
   ``e_c = alpha J - (J_prev - r)`` (``backward_bellman_error``): ``W_c <- W_c - l alpha e_c dJ/dW_c``,
   the gradient through ``J`` only, ``J_prev`` a stored number;
5. the critic's rescaling: a layer whose largest ``|w|`` passes 1.5 is divided by it (the code does not
   recompute ``J`` after it);
6. action cycles while ``E_a = J^2 / 2 > 0.005`` (at most 101): ``W_a <- W_a - l J dJ/dv dv/dW_a``;
7. no failure: ``J_prev = J`` and the trial goes on from the new state. A failure: the cycles above
   have run on the failed state; the trial ends, the plant restarts at the zero state (their code; a
   start uniform in ``plant.init_half_width`` where that is not 0: ``fresh_starts``), the step size
   at 0.3, ``J_prev = J`` of the start, and the redraw rule runs: over the last 6 trial lengths (zeros
   before the first trials, as the code's history starts), if all 5 adjacent differences are at most 5
   steps, both networks are drawn afresh from ``U[-1, 1]`` (the history is kept).

The code's ``while lfts < Tit`` ends a trial after 5999 steps (``Tit = 120 s / 0.02 s``), so its
success is 5999 steps without a failure (``conf/published/si_wang_cartpole.yaml`` sets
``protocol.balance_steps``). On the triple link (``plant=triple_link_cartpole``:
``conf/published/si_wang_triple_link_cartpole.yaml``) the rule runs He, Ni and Fu's setup: their
voltage-driven force ``F v`` (``rule.output=continuous``), their starts and failure, their networks.
It integrates with ``ode45``; here the library's RK4 at 0.02 s is the stand-in. Noise (``noise.*``)
is the library's: the networks read the sensors, the plant gets the actuators' force.
Departures from the code, each for a reason: the code's runs share one redraw history (it is not
reset between its sequential runs); here each learner starts its own, as the code's first run does.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar, cast

import torch

from slvsc_torch import rng
from slvsc_torch.closed_loop import NoiseDraw, closed_loop_step, where_rows
from slvsc_torch.compiling import loop
from slvsc_torch.control.actor import SiWangActor
from slvsc_torch.control.controller import SelfLearningController
from slvsc_torch.control.critic import SiWangCritic, bipolar_sigmoid
from slvsc_torch.errors import ConfigError, at_least, at_most, non_negative, one_of, positive
from slvsc_torch.learning.adhdp import DEFAULT_SETTINGS, ADHDPSettings
from slvsc_torch.learning.rule import LearningRule, State
from slvsc_torch.noise import measure
from slvsc_torch.plants.base import EulerLagrangePlant

T = TypeVar("T")
STREAM_CRITIC = 500  # uniform initial and redrawn critic weights (slvsc_torch.rng; + 16 k per tensor)
STREAM_ACTOR = 600  # the action network's
OUTPUTS = ("sign", "continuous")  # rule.output: the force F sign(v) or F v (applied_force)


@dataclass(frozen=True)
class SiWangSettings:
    """The rule's settings (``rule.*``), at the Si lab's code's values."""

    alpha: float = 0.95  # discount: e_c = alpha J(t) - [J(t-1) - r(t)]
    failure_reinforcement: float = -1.0  # r at a failure (0 otherwise)
    lr_initial: float = 0.3  # both networks' step size at a trial's start (Initlc, Initla)
    lr_drop: float = 0.05  # subtracted every lr_every steps of the trial
    lr_every: int = 5
    lr_below: float = 0.01  # a step size below this is set to lr_floor
    lr_floor: float = 0.005
    critic_cycles: int = 50  # Ncrit: cycles run while E_c > critic_stop and cycle <= this (51 at most)
    critic_stop: float = 0.05  # Tc
    actor_cycles: int = 100  # Nact, likewise
    actor_stop: float = 0.005  # Ta
    rescale: float = 1.5  # a critic layer whose largest |w| passes this is divided by it
    init_range: float = 1.0  # weights drawn from U[-init_range, init_range] at the start and at a redraw
    redraw_history: int = 6  # trial lengths the redraw rule looks at (lfts_history)
    redraw_diff: int = 5  # adjacent lengths this close (in steps) count as stuck (max_lfts_diff)
    redraw_count: int = 5  # this many stuck pairs redraw both networks (max_stuck_count)
    output: str = "sign"  # the force: F sign(v) (their code) or F v ("continuous"; applied_force)

    def check(self) -> None:
        """One range rule per field, each a ``ConfigError`` line naming ``rule.<field>``. The upper
        bounds: step sizes (and their drop) at most 10, 33 times the code's 0.3; initial weights within
        +/-100 (past that every bipolar unit is saturated); at most 10**4 inner cycles per step (each
        a gradient step of every learner); a redraw history of at most 100 trial lengths, since every
        learner keeps it, ``(N, redraw_history)`` int64 (0.8 GB at config.MAX_LEARNERS learners; the
        code's is 6)."""
        check_ranges(
            self,
            ("lr_initial", "lr_floor", "critic_stop", "actor_stop", "init_range", "rescale"),
            (("lr_every", 1, 10**6), ("critic_cycles", 0, 10**4), ("actor_cycles", 0, 10**4),
             ("redraw_history", 2, 100), ("redraw_diff", 0, 10**9), ("redraw_count", 1, 99)),
        )  # fmt: skip


def one_actuator(rule: str, plant, controller) -> None:
    """Refuses, in one line, a plant whose actuators are not one: Si and Wang's rule and GrHDP are
    written for one force."""
    if controller.n_inputs != 1:
        raise ValueError(
            f"rule={rule} is written for one actuator; {type(plant).__name__} has "
            f"{controller.n_inputs} actuators"
        )


def check_ranges(st: Any, positives: tuple[str, ...], ranges: tuple[tuple[str, int, int], ...]) -> None:
    """The range rules that ``SiWangSettings`` and ``GrHDPSettings`` share, each a ``ConfigError`` line
    naming ``rule.<field>``: ``output`` one of ``OUTPUTS``, ``alpha`` in (0, 1],
    ``failure_reinforcement`` within +/-1e6, the fields ``positives`` > 0, the step-size fields within
    [0, 10] and ``init_range`` at most 100, each integer field of ``ranges`` within its ``(name, low,
    high)``, and ``redraw_count`` at most the adjacent pairs of ``redraw_history``."""
    p = lambda name: f"rule.{name}"  # noqa: E731
    one_of(p("output"), st.output, OUTPUTS)
    if not 0.0 < st.alpha <= 1.0:
        raise ConfigError(f"rule.alpha={st.alpha!r} is not allowed; it must satisfy 0 < alpha <= 1")
    if not -1e6 <= st.failure_reinforcement <= 1e6:
        raise ConfigError(
            f"rule.failure_reinforcement={st.failure_reinforcement!r} is not allowed; "
            "it must be a finite number within +/-1e6"
        )
    for name in positives:
        positive(p(name), getattr(st, name))
    for name in ("lr_drop", "lr_below"):
        non_negative(p(name), getattr(st, name))
    for name in ("lr_initial", "lr_drop", "lr_floor", "lr_below"):
        at_most(p(name), getattr(st, name), 10.0)
    at_most(p("init_range"), st.init_range, 100.0)
    for name, low, high in ranges:
        at_least(p(name), getattr(st, name), low)
        at_most(p(name), getattr(st, name), high)
    if st.redraw_count > st.redraw_history - 1:
        raise ConfigError(
            f"rule.redraw_count={st.redraw_count!r} is not allowed; it must be <= "
            f"rule.redraw_history - 1 ({st.redraw_history - 1}), the adjacent pairs there are"
        )


def settings_of(kind: type[T], args: dict[str, Any], rule: str) -> T:
    """The settings dataclass ``kind`` (numbers and strings, with a ``check`` method) from the ``rule``
    entry's own fields, typed and range-checked: one ``ConfigError`` line naming ``rule.<field>``; ``rule``
    names the rule in the line for an unknown field (``rule=si_wang takes: ...``)."""
    known = {f.name for f in dataclasses.fields(kind)}  # type: ignore[arg-type]  # a dataclass
    for k in args:
        if k not in known:
            raise ConfigError(f"unknown config field 'rule.{k}'; rule={rule} takes: {sorted(known)}")
    values: dict[str, Any] = {}
    for f in dataclasses.fields(kind):  # type: ignore[arg-type]
        if f.name in args:
            v, kind_of = args[f.name], type(f.default)
            number = isinstance(v, (int, float)) and not isinstance(v, bool)
            ok = isinstance(v, str) if kind_of is str else number
            if not ok or (kind_of is int and not isinstance(v, int)):
                raise ConfigError(f"rule.{f.name}={v!r} is not allowed; it must be {kind_of.__name__}")
            values[f.name] = float(v) if kind_of is float else v
    settings = kind(**values)
    settings.check()  # type: ignore[attr-defined]  # each settings class has one
    return settings


def settings_from(args: dict[str, Any]) -> SiWangSettings:
    """``SiWangSettings`` from the ``rule`` entry's own fields, range-checked: one ``ConfigError`` line
    naming the field."""
    return settings_of(SiWangSettings, args, "si_wang")


# --- small pure functions (the code's equations) ----------------------------------------------------
def backward_bellman_error(J: torch.Tensor, J_prev: torch.Tensor, r: torch.Tensor, alpha) -> torch.Tensor:
    """Si and Wang's critic error ``e_c = alpha J(t) - [J(t-1) - r(t)]`` (their Eq. 2; ``J(t-1)``
    a stored number)."""
    return alpha * J - (J_prev - r)


class StepSizes(Protocol):
    """The stepwise schedule's settings (``SiWangSettings``'s, ``GrHDPSettings``'s)."""

    @property
    def lr_initial(self) -> float: ...
    @property
    def lr_drop(self) -> float: ...
    @property
    def lr_every(self) -> int: ...
    @property
    def lr_below(self) -> float: ...
    @property
    def lr_floor(self) -> float: ...


def stepwise_rate(k: torch.Tensor, s: StepSizes) -> torch.Tensor:
    """The step size at the ``k``-th step of a trial (``k = 1, 2, ...``): ``lr_initial`` less
    ``lr_drop`` for every ``lr_every`` steps, set to ``lr_floor`` once below ``lr_below`` (their code's
    ``if rem(lfts, 5) == 0: lc = lc - 0.05; if lc < 0.01: lc = 0.005``, in closed form)."""
    lr = s.lr_initial - s.lr_drop * torch.div(k, s.lr_every, rounding_mode="floor").double()
    return torch.where(lr < s.lr_below, torch.full_like(lr, s.lr_floor), lr)


def applied_force(v: torch.Tensor, F: float, output: str) -> torch.Tensor:
    """The force the plant gets from the action network's output ``v`` in (-1, 1): ``F sign(v)``
    (``v >= 0``: ``+F``; the Si lab's cart-pole code), or ``F v`` for ``output="continuous"`` (He, Ni
    and Fu's triple link: a voltage ``30 v`` within +/-30 V at 24.7125 N/V, ``F = 741.375`` N)."""
    if output == "continuous":
        return F * v
    return torch.where(v >= 0, F, -F).to(v.dtype)


def critic_forward(pc: dict, z: torch.Tensor, v: torch.Tensor):
    """``(J, p)``: the critic's output and hidden units at ``[z, v]`` (``(N, 4)``, ``(N, 1)``)."""
    p = bipolar_sigmoid(torch.einsum("ni,nhi->nh", torch.cat((z, v), -1), pc["W1"]))
    return (p * pc["w2"]).sum(-1), p


def actor_forward(pa: dict, z: torch.Tensor):
    """``(v, g)``: the action network's output ``(N, 1)`` and hidden units ``(N, hidden)``."""
    g = bipolar_sigmoid(torch.einsum("ni,nhi->nh", z, pa["W1"]))
    return bipolar_sigmoid(torch.einsum("nh,nmh->nm", g, pa["w2"])), g


def critic_cycle(pc: dict, z, v, p, e_c, lr, alpha) -> dict:
    """One critic update of the code: ``W <- W - l alpha e_c dJ/dW`` (``dJ/dW_c1`` from the hidden
    units ``p`` of the last forward pass, with the old ``w_c2``)."""
    gain = (lr * alpha * e_c).unsqueeze(-1)  # (N, 1)
    inp = torch.cat((z, v), -1)
    back = gain * pc["w2"] * 0.5 * (1.0 - p**2)  # (N, hidden)
    return {"W1": pc["W1"] - back.unsqueeze(-1) * inp.unsqueeze(1), "w2": pc["w2"] - gain * p}


def actor_cycle(pa: dict, pc: dict, z, v, g, p, J, lr) -> dict:
    """One action update of the code: ``W <- W - l J dJ/dv dv/dW`` with ``dJ/dv = sum_i w_c2,i (1 -
    p_i^2) / 2 W_c1,i,v`` from the critic's last hidden units ``p`` (``v`` the critic's last input)."""
    return through_critic_cycle(pa, pc, z, v, g, p, J, lr, -1)


def through_critic_cycle(pa: dict, pc: dict, inp, out, g, p, dE_dJ, lr, column: int) -> dict:
    """One update of a bipolar-output network ``out = bsig(w2 . bsig(W1 inp))`` (hidden units ``g``)
    whose output is the critic's input ``column``: ``W <- W - l dE/dJ dJ/dout dout/dW``, with ``dJ/dout
    = sum_i w_c2,i (1 - p_i^2) / 2 W_c1,i,column`` from the critic's last hidden units ``p``. The
    action network (``actor_cycle``: ``dE/dJ = J``, ``v`` last) and GrHDP's reference network
    (``dE/dJ = alpha e``, ``s`` before ``v``)."""
    dJ_dout = (pc["w2"] * 0.5 * (1.0 - p**2) * pc["W1"][..., column]).sum(-1)  # (N,)
    gain = (lr * dE_dJ * dJ_dout).unsqueeze(-1) * 0.5 * (1.0 - out**2)  # (N, 1): times dout/dq
    back = gain * pa["w2"][:, 0] * 0.5 * (1.0 - g**2)  # (N, hidden)
    return {"W1": pa["W1"] - back.unsqueeze(-1) * inp.unsqueeze(1), "w2": pa["w2"] - (gain * g).unsqueeze(1)}


def uniform_weights(seed, ids, draws, like: dict, stream: int, init_range: float) -> dict:
    """Weights shaped like ``like`` from ``U[-init_range, init_range]`` (the code's ``(rand - 0.5) *
    2``), each learner's ``draws``-th draw; tensor ``k`` (sorted by name) on ``stream + 16 k``."""
    out = {}
    for k, name in enumerate(sorted(like)):
        w = like[name]
        n_per = w[0].numel()
        counter = draws.view(-1, 1) * n_per + torch.arange(n_per, device=w.device).view(1, -1)
        u = rng.uniform(seed, ids.view(-1, 1), counter, stream + 16 * k, torch.float64)
        out[name] = ((2.0 * u - 1.0) * init_range).view(w.shape).to(w.dtype)
    return out


def inner_cycles(error, update, carry: tuple, stop, most, compiled: bool) -> tuple:
    """The inner cycles of one sampling step, per learner: ``while E = error(*carry)^2 / 2 > stop and
    cycles < most: carry = update(e, *carry)`` with ``e`` that error (``most`` counts the cycles: the Si lab's
    ``cyc <= Ncrit`` is ``most = Ncrit + 1``). Every tensor of ``carry`` has the learners on its first
    axis; a learner whose loop has ended keeps its carry while the others go on. Eager a Python loop
    that ends once every learner's has, compiled one ``while_loop`` (``compiling.loop``). Returns the
    last carry."""

    def running(c, carry):  # which learners' loops go on, and their errors
        e = error(*carry)
        return (0.5 * e**2 > stop) & (c < most), e

    def body(c, halt, *carry):
        on, e = running(c, carry)
        new = update(e, *carry)
        carry = tuple(
            torch.where(on.view(-1, *[1] * (t.dim() - 1)), n, t) for n, t in zip(new, carry, strict=True)
        )
        halt = ~running(c + 1, carry)[0].any()
        return (c + 1, halt, *carry)

    c0 = torch.zeros((), dtype=torch.long, device=carry[0].device) if compiled else 0
    halt = ~running(0, carry)[0].any()
    if compiled:
        # the loop's first pass always runs, a no-op for every learner whose loop has ended: torch
        # 2.13's inductor returns wrong values for the carry of a while_loop that runs no pass
        # (tests/test_si_wang_rule.py's compiled-equals-eager test caught it, as ADHDP's did)
        halt = torch.zeros_like(halt)
    return loop(lambda c, halt, *_: ~halt, body, (c0, halt, *carry), compiled)[2:]


def rescale_past(params: dict, threshold: float | torch.Tensor) -> dict:
    """Si and Wang's rescaling (their code's ``if max(max(abs(w))) > 1.5: w = w / max(max(abs(w)))``):
    per learner, each weight tensor whose largest ``|w|`` passes ``threshold`` is divided by it."""
    out = {}
    for k, w in params.items():
        top = w.reshape(w.shape[0], -1).abs().amax(1).view(-1, *[1] * (w.dim() - 1))
        limit = torch.as_tensor(threshold, dtype=w.dtype, device=w.device)
        out[k] = torch.where(top > limit, w / top, w)
    return out


def reading(x: torch.Tensor, level: dict, divisor: torch.Tensor, seed, ids, counter) -> torch.Tensor:
    """The networks' input ``x / scale`` of the sensors' reading of ``x`` (``level``: the state's noise
    levels, ``divisor`` the inputs' scale)."""
    if level:
        x = measure(x, level, seed, ids, counter.expand_as(ids))
    return x / divisor.to(x.dtype)


def noise_levels(noise, device) -> dict:
    """The noise levels switched on, as float64 tensors of the state (as ``ADHDP``'s): one compiled
    graph serves every level."""
    return {k: torch.tensor(v, dtype=torch.float64, device=device) for k, v in noise.active.items()}


def fresh_starts(half_width: list[float], seed, counter, ids, dtype) -> torch.Tensor:
    """Starts and restarts uniform in ``plant.init_half_width``, drawn for (learner, ``counter``); where
    every width is 0 (the Si lab's code, their cart-pole) the zero state, drawn from no stream."""
    if not any(half_width):
        return torch.zeros(len(ids), len(half_width), dtype=dtype, device=ids.device)
    return rng.random_states(seed, ids, counter.expand_as(ids), half_width, rng.STREAM_INIT, dtype)


def start_state(rule, seed, ids, x, params: dict, J_prev: torch.Tensor, level: dict, history: int) -> dict:
    """The state a rule of their protocol (``SiWang``, ``GrHDP``) starts from: learners ``ids`` at
    ``x`` with ``params``, no step, failure or redraw yet, ``history`` trial lengths of zero."""
    n, dev = len(ids), ids.device
    zero = torch.zeros((), dtype=torch.long, device=dev)
    return {
        "seed": seed,
        "hyper": level,
        "plant": rule.plant.parameter_tensors(dev),
        "ids": ids,
        "x": x,
        "step": zero,
        "failures": torch.zeros(n, dtype=torch.long, device=dev),
        "trial_steps": torch.zeros(n, dtype=torch.long, device=dev),
        "diverged": torch.zeros(n, dtype=torch.bool, device=dev),
        "params": params,
        "J_prev": J_prev,
        "history": torch.zeros(n, history, dtype=torch.long, device=dev),
        "reinits": torch.zeros(n, dtype=torch.long, device=dev),
    }


class RedrawRule(Protocol):
    """The redraw rule's settings (``SiWangSettings``'s, ``GrHDPSettings``'s)."""

    @property
    def redraw_diff(self) -> int: ...
    @property
    def redraw_count(self) -> int: ...


def redraw_due(history: torch.Tensor, s: RedrawRule) -> torch.Tensor:
    """The code's redraw rule over each learner's last trial lengths ``(N, redraw_history)``: at least
    ``redraw_count`` adjacent pairs within ``redraw_diff`` steps (their ``count == max_stuck_count``;
    every entry is a failed trial, since a success ends the run)."""
    close = (history[:, 1:] - history[:, :-1]).abs() <= s.redraw_diff
    return close.sum(1) == s.redraw_count


class SiWang(LearningRule):
    """Si and Wang's direct HDP on ``SiWangCritic`` and ``SiWangActor`` (the module docstring's step)."""

    check_arguments = staticmethod(settings_from)  # build.check runs it before any work
    SPEC_ARGS = tuple(f.name for f in dataclasses.fields(SiWangSettings))  # its rule.* (in **args)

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
        if not isinstance(controller.critic, SiWangCritic) or not isinstance(controller.actor, SiWangActor):
            raise ValueError(
                "rule=si_wang needs critic.model SiWangCritic and actor.model SiWangActor "
                "(critic=si_wang actor=si_wang; conf/rule/si_wang.yaml selects them)"
            )
        if controller.critic.hparams["scale"] != controller.actor.hparams["scale"]:
            raise ValueError("rule=si_wang takes one input scaling: critic.model.scale = actor.model.scale")
        one_actuator("si_wang", plant, controller)
        self.controller, self.plant, self.settings = controller, plant, settings
        self.seed, self.dtype = int(seed), dtype
        self.device = controller.device
        self.noise = settings.noise
        self.limits = plant.failure_limits_tensor(torch.zeros((), dtype=dtype, device=self.device))
        self.force = float(plant.input_limits[0])
        self.divisor = cast(torch.Tensor, controller.critic.divisor)  # the code's NF
        self.init_half_width = [float(w) for w in plant.init_half_width]  # 0 on their cart-pole

    # --- weights ---------------------------------------------------------------------------------
    def draw(self, seed, ids, draws, like: dict, stream: int) -> dict:
        """Weights shaped like ``like`` from ``U[-init_range, init_range]``, each learner's
        ``draws``-th draw (``uniform_weights``)."""
        return uniform_weights(seed, ids, draws, like, stream, self.rule.init_range)

    def init_state(self) -> State:
        n = self.controller.n_learners
        dev = self.device
        zero = torch.zeros((), dtype=torch.long, device=dev)
        seed = torch.tensor(self.seed, dtype=torch.long, device=dev)
        ids = torch.arange(n, device=dev)
        like = self.controller.parameters_dict()
        draws = torch.zeros(n, dtype=torch.long, device=dev)
        params = {
            "critic": self.draw(seed, ids, draws, like["critic"], STREAM_CRITIC),
            "actor": self.draw(seed, ids, draws, like["actor"], STREAM_ACTOR),
        }
        x = fresh_starts(self.init_half_width, seed, zero, ids, self.dtype)
        level = noise_levels(self.noise, dev)
        J_prev = self.start_J(params, x, level, seed, ids, zero)
        return cast(State, start_state(self, seed, ids, x, params, J_prev, level, self.rule.redraw_history))

    def start_J(self, params, x, level, seed, ids, counter) -> torch.Tensor:
        """``J`` at a trial's start (the code's ``Jprev = J`` before the trial's first step)."""
        z = reading(x, level, self.divisor, seed, ids, counter)
        v, _ = actor_forward(params["actor"], z)
        return critic_forward(params["critic"], z, v)[0]

    # --- the step --------------------------------------------------------------------------------
    def step(self, state: State, learn: bool = True) -> tuple[State, dict[str, torch.Tensor]]:
        """One sampling step of every learner (the module docstring's 1-7); a pure function."""
        st = self.rule
        s = cast(dict, state)
        pc, pa = dict(s["params"]["critic"]), dict(s["params"]["actor"])
        x, step, seed, ids, level = s["x"], s["step"], s["seed"], s["ids"], s["hyper"]
        F = self.force

        def act(y):
            return applied_force(actor_forward(pa, y / self.divisor.to(y.dtype))[0], F, st.output)

        plant = self.plant if self.eager else self.plant.with_parameters(s["plant"])
        t = closed_loop_step(plant, act, x, self.limits, NoiseDraw(level, seed, ids, step.expand_as(ids)))
        failed = t.failed
        x_next = where_rows(t.x_next.isfinite().all(-1), t.x_next, x)
        z = reading(x_next, level, self.divisor, seed, ids, step + 1)
        v, g = actor_forward(pa, z)
        J, p = critic_forward(pc, z, v)
        r = torch.where(failed, st.failure_reinforcement, 0.0).to(J.dtype)
        J_prev = s["J_prev"]
        e_c0 = backward_bellman_error(J, J_prev, r, st.alpha)
        if learn:
            lr = stepwise_rate(s["trial_steps"] + 1, st).to(J.dtype)
            pc, J, p = self.critic_cycles(pc, z, v, J, p, J_prev, r, lr)
            pc = rescale_past(pc, st.rescale)  # J and p stay as they were (the code recomputes neither)
            pa, v, J, p = self.actor_cycles(pa, pc, z, v, g, J, p, lr)
        new = dict(s)
        new["params"] = {"critic": pc, "actor": pa}
        new["step"] = next_step = step + 1
        new["failures"] = s["failures"] + failed.long()
        length = s["trial_steps"] + 1  # the trial's steps, the failing one included (the code's lfts)
        new["trial_steps"] = torch.where(failed, 0, length)
        start = fresh_starts(self.init_half_width, seed, next_step, ids, x.dtype)
        new["x"] = where_rows(failed, start, x_next)
        history = torch.where(
            failed.unsqueeze(-1), torch.cat((s["history"][:, 1:], length.unsqueeze(-1)), 1), s["history"]
        )
        new["history"] = history
        if learn:
            redraw = failed & redraw_due(history, st)
            reinits = s["reinits"] + redraw.long()
            for kind, stream in (("critic", STREAM_CRITIC), ("actor", STREAM_ACTOR)):
                fresh = self.draw(seed, ids, reinits, new["params"][kind], stream)
                new["params"][kind] = {
                    k: torch.where(redraw.view(-1, *[1] * (w.dim() - 1)), fresh[k], w)
                    for k, w in new["params"][kind].items()
                }
            new["reinits"] = reinits
        J_start = self.start_J(new["params"], new["x"], level, seed, ids, next_step)
        new["J_prev"] = torch.where(failed, J_start, J)
        return cast(State, new), {
            "x": x_next, "s": torch.zeros_like(J).unsqueeze(-1), "U": -r, "u": t.u, "failed": failed,
            "J": J, "e_c": e_c0, "e_a": J.clone(), "v": v[:, 0],
        }  # fmt: skip

    def critic_cycles(self, pc, z, v, J, p, J_prev, r, lr):
        """The code's ``while Ec > Tc & cyc <= Ncrit``, per learner; returns ``(pc, J, p)``."""
        st = self.rule

        def update(e_c, W1, w2, J, p):
            new = critic_cycle({"W1": W1, "w2": w2}, z, v, p, e_c, lr, st.alpha)
            return (new["W1"], new["w2"], *critic_forward(new, z, v))

        W1, w2, J, p = inner_cycles(
            lambda W1, w2, J, p: backward_bellman_error(J, J_prev, r, st.alpha), update,
            (pc["W1"], pc["w2"], J, p), st.critic_stop, st.critic_cycles + 1, torch.compiler.is_compiling(),
        )  # fmt: skip
        return {"W1": W1, "w2": w2}, J, p

    def actor_cycles(self, pa, pc, z, v, g, J, p, lr):
        """The code's ``while Ea > Ta & cyc <= Nact``, per learner; returns ``(pa, v, J, p)``."""
        st = self.rule

        def update(J, W1, w2, v, g, _, p):
            new = actor_cycle({"W1": W1, "w2": w2}, pc, z, v, g, p, J, lr)
            v_new, g_new = actor_forward(new, z)
            return (new["W1"], new["w2"], v_new, g_new, *critic_forward(pc, z, v_new))

        W1, w2, v, _, J, p = inner_cycles(
            lambda *carry: carry[4], update, (pa["W1"], pa["w2"], v, g, J, p), st.actor_stop,
            st.actor_cycles + 1, torch.compiler.is_compiling(),
        )  # fmt: skip
        return {"W1": W1, "w2": w2}, v, J, p
