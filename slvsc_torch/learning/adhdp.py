"""The online learning step of Section 4.2, written once as a pure function of tensors.

``ADHDP.step(state)`` is one sampling period for every learner at once: act, explore, step the plant,
detect a failure and restart, pay the utility (Eq. 5), update the critic (Eq. 15-16) and the action
model (Eq. 17-18), and guard against divergence. ``state`` holds everything that changes (weights,
plant states, counters, the rule's own memory); the constants (models' structure, plant, settings)
live in the ``ADHDP`` object. Gradients come from ``torch.func.grad`` over
``torch.func.functional_call`` of the learner modules, so every critic and action model that is a
``LearnerModule`` (the project's, or a user's own ``nn.Module`` of that shape) learns through the
same path, and ``torch.compile(fullgraph=True)`` takes the whole step as one graph.

- critic, Eq. (15)-(16): ``e_c = J(x_n, u_n) - [U_{n+1} + gamma J(x_{n+1}, u_{n+1})]``,
  ``W_c <- W_c - l_c dE_c/dW_c`` with ``E_c = e_c^2 / 2``, semi-gradient (the target is held fixed).
- action model, Eq. (17)-(18): ``e_a = J(x_n, u(x_n))``, ``W_a <- W_a - l_a dE_a/dW_a`` with
  ``E_a = e_a^2 / 2``, back-propagated through the critic into ``u`` and into ``W_a`` (straight-through
  the bang-bang map, see ``control/omega.py``).

Index convention: ``J(x_n, u_n)`` estimates ``sum_{i > n} gamma^{i-n-1} U_i``, the cost the action
``u_n`` brings; the paper's Eq. (6) also counts ``U_n``, which does not depend on ``u_n``.
A failed trial (the paper is silent; as in Si and Wang 2001) ends with the fixed target
``failure_cost`` and no bootstrap; ``failure_cost=None`` bootstraps through the failed state instead.
The paper's Eq. (15) is written with the indices shifted (``e_c(n+1) = B J(n) - J(n+1)``); the
standard temporal-difference reading above is what its Eq. (13) iteration means.

Options beyond the paper (off by default, except the four that docs/results.md measured into the
default: ``actor_explore=0.05`` within ``actor_explore_s=30``, ``actor_update_on_failure=False`` and
``failure_cost=10``):

- ``actor_explore > 0``: during learning only, each actuator's applied force is replaced by the other
  element of ``{-F_i, +F_i}`` with this probability. A deterministic bang-bang action leaves the
  critic's ``u`` dependence (Eq. 14, 18) unobserved near most states. ``actor_explore_s``: the flips
  happen only in the first ``actor_explore_s`` seconds of each trial (None: all along). Si and Wang
  do not flip at all. The default, 30 s, is the paper's learning time, so a 30-s run flips as if
  there were no limit, while a learner that goes on learning long after a trial holds stops
  flipping in it (without the limit no learner held 600,000 steps; docs/literature.md measures it).
  Once a trial's flips have stopped, the action model follows Eq. (18) only where the critic prefers
  the other force (per actuator, ``J(x, -u_i) < J(x, u)``, a perceptron's rule): the paper is silent
  on how updates stop once a law holds, and Eq. (18) as written keeps moving a law that holds
  towards the stability edge (docs/suite.md measures it on the Furuta pendulum). A 30-s run never
  reaches that phase.
- ``actor_update_on_failure=False`` (the default): the action model is not updated on the step that
  fails. The paper is silent; updating there (the literal reading) makes the action model follow a
  critic whose ``u`` dependence at the pre-failure state was just raised for the applied force, i.e.
  it blames the last action for a failure that was decided many steps earlier (docs/results.md
  measures it).
- ``restart_s``: a learning trial that has lasted ``restart_s`` seconds restarts from a fresh state
  in the start box, as after a failure but with no failure counted and the Bellman target
  bootstrapped through the state reached (the transition is real; only the next start is new). The
  paper learns one trial of 30 s; a learner that holds its first start early then sees no other, and
  its law is tested from ten fresh ones (docs/suite.md measures it).
- ``noise``: actuator and sensor noise (``slvsc_torch/noise.py``, Si and Wang's conditions): the
  controller acts on and learns from the sensors' reading, the plant steps with the delivered force,
  failure reads the true state.
- ``critic_cycles`` / ``actor_cycles``: that many critic (action-model) steps of Eq. (16) (Eq. 18) on
  the same transition per sampling step (the paper's: one each). Si and Wang's (2001) inner cycles,
  with their stopping thresholds and their step-size schedule, are their own rule's
  (``rule=si_wang``, ``learning/si_wang.py``), as is He, Ni and Fu's (``rule=grhdp``,
  ``learning/grhdp.py``); this rule's settings are Chen et al.'s alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import torch
from torch.func import grad

from slvsc_torch import rng
from slvsc_torch.closed_loop import NoiseDraw, closed_loop_step, where_rows
from slvsc_torch.compiling import loop
from slvsc_torch.control.controller import SelfLearningController
from slvsc_torch.control.surface import sliding_surface, utility
from slvsc_torch.errors import ConfigError, at_least, at_most, non_negative, positive
from slvsc_torch.learning.rule import LearningRule, State
from slvsc_torch.noise import Noise, measure
from slvsc_torch.plants.base import EulerLagrangePlant

# the most inner cycles of one sampling step, each model (rule=si_wang's cap too; Si and Wang run 50
# and 100): every cycle is a gradient step of every learner, so 10**4 is already minutes per step
MAX_CYCLES = 10**4
# float settings, tensors of the state (None: not used)
HYPER = ("gamma", "lr_critic", "lr_actor", "failure_cost", "actor_explore", "actor_explore_s", "restart_s")


@dataclass(frozen=True)
class ADHDPSettings:
    """The rule's settings, named as the config names them: ``critic_cycles`` is ``critic.cycles``,
    ``failure_cost`` is ``failure.cost`` (``config_path``), with the config's defaults (the config's
    schema takes its defaults from here), so that ``ADHDP(controller, plant)`` learns by the rule
    that ``scripts/train.py`` runs. ``check`` holds the one range rule of each field."""

    gamma: float = 0.95  # discount of Eq. (6), Section 5.2
    lr_critic: float = 0.03  # l_c of Eq. (16)
    lr_actor: float = 0.03  # l_a of Eq. (18)
    critic_cycles: int = 1  # critic updates per sampling step, on the same transition
    actor_cycles: int = 1
    actor_explore: float = 0.05  # probability of flipping an applied force, while learning
    actor_explore_s: float | None = 30.0  # flips only in a trial's first this many s, then greedy Eq. (18)
    actor_update_on_failure: bool = False  # also update the action model on the step that fails
    failure_cost: float | None = 10.0  # Bellman target of a failed step; None: bootstrap (paper silent)
    # a learning trial that has lasted this long restarts from the start box, as a failure does but
    # with no failure (the Bellman target bootstraps through the state reached); None: only failures
    # restart. The paper is silent (it learns one 30-s trial); see the module docstring
    restart_s: float | None = None
    critic_init_std: float = 0.1  # weights start ~ N(0, init_std^2) (build_controller)
    actor_init_std: float = 0.1
    noise: Noise = Noise()  # actuator and sensor noise (slvsc_torch/noise.py); none by default

    def check(self) -> None:
        p = config_path
        if not 0.0 < self.gamma < 1.0:
            raise ConfigError(f"gamma={self.gamma!r} is not allowed; it must satisfy 0 < gamma < 1")
        for name in ("lr_critic", "lr_actor"):  # 0 holds that model's weights where they are
            non_negative(name, getattr(self, name))
        for name in ("critic_cycles", "actor_cycles"):
            at_least(p(name), getattr(self, name), 1)
            at_most(p(name), getattr(self, name), MAX_CYCLES)
        if self.failure_cost is not None:
            non_negative(p("failure_cost"), self.failure_cost)
        for name in ("critic_init_std", "actor_init_std"):
            non_negative(p(name), getattr(self, name))
        for name in ("actor_explore_s", "restart_s"):
            if getattr(self, name) is not None:
                positive(p(name), getattr(self, name))
        if not 0.0 <= self.actor_explore <= 1.0:
            raise ConfigError(f"actor.explore={self.actor_explore!r} is not allowed; it must be in [0, 1]")
        try:
            self.noise.check()
        except ValueError as exc:
            raise ConfigError(str(exc)) from None


DEFAULT_SETTINGS = ADHDPSettings()


def config_path(name: str) -> str:
    """Where setting ``name`` sits in the config: ``critic_cycles`` is ``critic.cycles``."""
    head, _, rest = name.partition("_")
    return f"{head}.{rest}" if head in ("critic", "actor", "failure") else name


def transition_cost(
    x_next: torch.Tensor, c0: float | list[float], delta: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Sliding variable ``s`` (Eq. 3) and utility ``U`` (Eq. 5) of a state."""
    s = sliding_surface(x_next, c0)
    return s, utility(s, delta.to(s.dtype))


def _per_learner(mask: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    return mask.view(-1, *([1] * (like.dim() - 1)))


class ADHDP(LearningRule):
    """The learning step of ``N`` independent learners, each with its own plant (Section 4.2, 5.2).

    On a failure (``out_of_bounds``: one of the plant's ``failure_limits`` crossed, or a non-finite
    state) the learner's plant restarts from a fresh random state in the plant's ``init_half_width``,
    drawn for that learner and step, and ``failures`` counts it; a non-finite state never reaches the
    weights. A learner whose weights would become non-finite keeps its previous weights and is marked
    ``diverged``; it gets no further updates, and the other learners are untouched.
    """

    def __init__(
        self,
        controller: SelfLearningController,
        plant: EulerLagrangePlant,
        settings: ADHDPSettings = DEFAULT_SETTINGS,
        *,
        seed: int = 0,
        dtype: torch.dtype = torch.float32,
    ) -> None:
        settings.check()
        self.controller, self.plant, self.settings = controller, plant, settings
        self.seed, self.dtype = int(seed), dtype
        self.device = controller.device
        self.init_half_width = [float(w) for w in plant.init_half_width]  # the plant's spec
        self.limits = plant.failure_limits_tensor(torch.zeros((), dtype=dtype, device=self.device))
        # eager only (data-dependent shortcuts a compiled graph cannot take): skip the restart draw on
        # a step with no failure
        self.eager = False

    # --- state ----------------------------------------------------------------------------------
    def init_state(self) -> State:
        """The state before the first step: the controller's weights, fresh plant states."""
        n, st = self.controller.n_learners, self.settings
        zero = torch.zeros((), dtype=torch.long, device=self.device)
        # the seed is a tensor, not a constant of the compiled graph: every seed runs the same graph
        seed = torch.tensor(self.seed, dtype=torch.long, device=self.device)
        # the float settings are tensors too (float64, cast where used, so that their values are the
        # Python numbers'): a sweep over gamma or the step sizes runs one compiled graph
        hyper = {k: getattr(st, k) for k in HYPER if getattr(st, k) is not None}
        hyper.update(st.noise.active)  # the noise levels switched on, e.g. "sensor_uniform"
        # the learners' numbers, which every random draw hashes: a state's own, so that a block of its
        # learners (Trainer) steps as those learners do in the whole
        ids = torch.arange(n, device=self.device)
        x = self.fresh_states(seed, zero, ids)
        state: State = {
            "seed": seed,
            "hyper": {k: torch.tensor(v, dtype=torch.float64, device=self.device) for k, v in hyper.items()},
            # the plant's physical parameters, likewise: a model-error sweep runs one compiled graph
            # (the compiled step reads them from here, the eager one from the plant)
            "plant": self.plant.parameter_tensors(self.device),
            "ids": ids,
            "x": x,
            "step": zero,
            "failures": torch.zeros(n, dtype=torch.long, device=self.device),
            "trial_steps": torch.zeros(n, dtype=torch.long, device=self.device),
            "diverged": torch.zeros(n, dtype=torch.bool, device=self.device),
            "params": {
                k: {n_: p.clone() for n_, p in v.items()}
                for k, v in self.controller.parameters_dict().items()
            },
        }
        return state

    def fresh_states(self, seed: torch.Tensor, counter: torch.Tensor, ids: torch.Tensor) -> torch.Tensor:
        """Start (and restart) states, uniform in ``init_half_width``, drawn for (learner, counter)."""
        return rng.random_states(
            seed, ids, counter.expand_as(ids), self.init_half_width, rng.STREAM_INIT, self.dtype
        )

    # --- the step -------------------------------------------------------------------------------
    def step(self, state: State, learn: bool = True) -> tuple[State, dict[str, torch.Tensor]]:
        """One sampling step for every learner: act, step the plant, learn, restart failures.

        A pure function of ``state`` (no tensor is changed in place): returns the new state and the
        step's record (``x`` the state reached, ``s``, ``U``, ``u``, ``failed``, ``J``, ``e_c``, ``e_a``).
        ``learn=False`` runs the same step with the weights left as they are (the untrained baseline).
        """
        ctrl, st = self.controller, self.settings
        params, x, step, seed, ids = state["params"], state["x"], state["step"], state["seed"], state["ids"]
        level = {k: state["hyper"][k] for k in st.noise.active}
        # with sensor noise the controller acts on, and learns from, what it measures; failure (the
        # restart) reads the true state
        draw = NoiseDraw(level, seed, ids, step.expand_as(ids))
        flip = None
        if st.actor_explore > 0.0:
            h = state["hyper"]
            explore = h["actor_explore"]

            def flip(u):
                flipped = self._explore_draw(seed, step, ids, u) < explore.to(u.dtype)
                early = self._exploring(state)
                if early is not None:  # only early in the trial under way
                    flipped = flipped & early.unsqueeze(-1)
                return torch.where(flipped, -u, u)

        # compiled, the plant's parameters come from the state (one graph for every true plant);
        # eager, the plant itself steps (the same bits, and a plant that keeps state of its own works)
        plant = self.plant if self.eager else self.plant.with_parameters(state["plant"])
        t = closed_loop_step(plant, lambda y: ctrl.act(y, params), x, self.limits, draw, flip)
        y, u, failed = t.y, t.u, t.failed
        x_next = where_rows(t.x_next.isfinite().all(-1), t.x_next, x)  # never into the weights
        y_next = x_next
        if level:  # the reading the next step acts on (the same draw: one reading per sample)
            y_next = measure(x_next, level, seed, ids, (step + 1).expand_as(ids))
        s_next, U_next = transition_cost(y_next, ctrl.c0, ctrl.delta)
        U_next = torch.where(failed, torch.ones_like(U_next), U_next)
        new = cast(State, dict(state))
        stats: dict[str, torch.Tensor]
        if learn:
            out = self.update(state, y, u, y_next, U_next, failed)
            stats = out.pop("stats")
            new.update(out)  # type: ignore[typeddict-item]  # update() gives State entries
        else:
            zeros = torch.zeros_like(U_next)
            with torch.no_grad():
                stats = {"J": self.value(y, u, params), "e_c": zeros, "e_a": zeros}
        new["step"] = next_step = step + 1
        new["failures"] = state["failures"] + failed.long()
        # the length of the trial under way: steps since the learner's last (re)start
        restart = failed
        if "restart_s" in state["hyper"]:  # a trial that has lasted restart_s starts again, unfailed
            lasted = (state["trial_steps"] + 1).double() * self.plant.tau
            restart = failed | (lasted >= state["hyper"]["restart_s"] - 0.5 * self.plant.tau)
        new["trial_steps"] = torch.where(restart, 0, state["trial_steps"] + 1)
        if self.eager and not bool(restart.any()):
            new["x"] = x_next
        else:
            new["x"] = where_rows(restart, self.fresh_states(seed, next_step, ids), x_next)
        return new, {"x": x_next, "s": s_next, "U": U_next, "u": u, "failed": failed, **stats}

    def value(self, x: torch.Tensor, u: torch.Tensor, params: dict) -> torch.Tensor:
        """The critic's ``J(x, u)`` under ``params`` (a rule that feeds the critic more overrides it)."""
        return self.controller.J(x, u, params)

    def _exploring(self, state: State) -> torch.Tensor | None:
        """``(N,)``: whether the trial under way is still in its first ``actor_explore_s`` seconds,
        where it flips; None without that limit (flips all along, no greedy phase)."""
        if "actor_explore_s" not in state["hyper"]:
            return None
        return state["trial_steps"].double() * self.plant.tau < state["hyper"]["actor_explore_s"]

    def _explore_draw(
        self, seed: torch.Tensor, step: torch.Tensor, ids: torch.Tensor, u: torch.Tensor
    ) -> torch.Tensor:
        """One uniform number per (learner, actuator, step); actuator ``i`` has its own stream."""
        m = u.shape[-1]
        ids = ids.view(-1, 1) if m > 1 else ids
        streams = rng.STREAM_EXPLORE + 16 * torch.arange(m, device=u.device) if m > 1 else rng.STREAM_EXPLORE
        draw = rng.uniform(seed, ids, step.expand_as(ids), streams, u.dtype)
        return draw.view(-1, m)

    def update(self, state, x, u, x_next, U_next, failed) -> dict:
        """Eq. (15)-(18) on one transition per learner: new ``params`` and ``diverged``, with
        ``stats`` = per-learner ``J``, ``e_c``, ``e_a`` before the update."""
        batch = [t.unsqueeze(1) for t in (x, u, x_next, U_next, failed)]  # (N, 1, ...): one transition
        pc, pa = dict(state["params"]["critic"]), dict(state["params"]["actor"])
        diverged, h = state["diverged"], state["hyper"]
        pc, diverged, J, e_c = self._critic_cycles(
            state, pc, diverged, lambda pc: self._critic_loss(pc, pa, h, *batch)
        )
        e_a = torch.zeros_like(e_c)
        if self.controller.actor is not None:
            early = self._exploring(state) if self.settings.actor_explore > 0.0 else None
            settled = None if early is None else ~early  # the trial's flips have stopped
            pa, diverged, e_a = self._actor_cycles(
                state, pa, diverged, failed, lambda pa: self._actor_loss(pa, pc, batch[0], settled)
            )
        return {
            "params": {"critic": pc, "actor": pa},
            "diverged": diverged,
            "stats": {"J": J.detach(), "e_c": e_c.detach(), "e_a": e_a.detach()},
        }

    def _critic_cycles(self, state, pc, diverged, loss):
        """Eq. (16) ``critic_cycles`` times on the same transition: ``loss(pc)`` gives
        ``(E_c, (J, e_c))``. Returns the new weights, ``diverged``, and ``J``, ``e_c`` of the last
        cycle, shape ``(N,)``."""
        lr = state["hyper"]["lr_critic"]

        def cycle(c, pc, diverged):
            grads, (J, e_c) = grad(loss, has_aux=True)(pc)
            pc, diverged = self._sgd(pc, grads, lr, diverged)
            return pc, diverged, (J[:, 0], e_c[:, 0])

        pc, diverged, (J, e_c) = self._repeat(self.settings.critic_cycles, cycle, pc, diverged, 2)
        return pc, diverged, J, e_c

    def _actor_cycles(self, state, pa, diverged, failed, loss):
        """Eq. (18) ``actor_cycles`` times: ``loss(pa)`` gives ``(E_a, J_a)``; a failing learner is
        held unless ``actor_update_on_failure``. Returns the new weights, ``diverged`` and ``e_a`` of
        the last cycle, shape ``(N,)``."""
        st = self.settings
        lr = state["hyper"]["lr_actor"]
        hold = None if st.actor_update_on_failure else failed

        def cycle(c, pa, diverged):
            grads, J_a = grad(loss, has_aux=True)(pa)
            pa, diverged = self._sgd(pa, grads, lr, diverged, hold)
            return pa, diverged, (J_a[:, 0],)

        pa, diverged, (e_a,) = self._repeat(st.actor_cycles, cycle, pa, diverged, 1)
        return pa, diverged, e_a

    def _repeat(self, n: int, cycle, params: dict, diverged: torch.Tensor, n_stats: int):
        """``cycle(c, params, diverged) -> (params, diverged, stats)`` for ``c = 0 .. n - 1``; returns
        the last ``params``, ``diverged`` and ``stats`` (``n_stats`` per-learner tensors). Outside a
        compiled graph, a Python loop; inside one with ``n > 1``, a ``while_loop``
        (``compiling.loop``), so that many cycles are one loop, not many copies."""
        if n == 1:
            return cycle(0, params, diverged)
        compiled = torch.compiler.is_compiling()
        # the loop runs cycle 0 too: torch 2.13's inductor returns wrong values for a carried input of
        # a loop that runs no iteration (tests/test_engine.py's inner-cycles test caught it)
        names = list(params)
        like = next(iter(params.values()))
        stats = [like.new_zeros(diverged.shape) for _ in range(n_stats)]

        def body(c, diverged, *rest):
            new, diverged, stats = cycle(c, dict(zip(names, rest[n_stats:], strict=True)), diverged)
            stats = (s.contiguous() for s in stats)  # a carry keeps its layout: J[:, 0] is a strided view
            return (c + 1, diverged, *stats, *(new[name] for name in names))

        # eager, the cycle's number is a Python int (the loop's test is then Python's)
        c0 = torch.zeros((), dtype=torch.long, device=diverged.device) if compiled else 0
        out = loop(lambda c, *_: c < n, body,
                   (c0, diverged, *stats, *(params[name] for name in names)), compiled)  # fmt: skip
        return dict(zip(names, out[2 + n_stats :], strict=True)), out[1], tuple(out[2 : 2 + n_stats])

    def _target(self, h, pc, pa, x_next, U_next, failed) -> torch.Tensor:
        """``U_{n+1} + gamma J(x_{n+1}, u_{n+1})``, or ``failure_cost`` where the trial failed."""
        params = {"critic": pc, "actor": pa}
        J_next = self.controller.J(x_next, self.controller.act(x_next, params), params)
        target = U_next + h["gamma"].to(U_next.dtype) * J_next
        if self.settings.failure_cost is not None:
            target = torch.where(failed, h["failure_cost"].to(target.dtype).expand_as(target), target)
        return target

    def _critic_loss(self, pc, pa, h, x, u, x_next, U_next, failed):
        """``sum over learners of mean_batch e_c^2 / 2`` (Eq. 15), the target held fixed
        (semi-gradient); aux: ``J`` and ``e_c``."""
        held = {k: v.detach() for k, v in pc.items()}
        target = self._target(h, held, pa, x_next, U_next, failed).detach()
        J = self.controller.J(x, u, {"critic": pc, "actor": pa})
        e_c = J - target
        return 0.5 * (e_c**2).mean(1).sum(), (J.detach(), e_c.detach())

    def _actor_loss(self, pa, pc, x, settled=None):
        """``sum over learners of mean_batch E_a``, ``E_a = e_a^2 / 2`` with ``e_a = J(x, u(x))``
        (Eq. 17); aux: ``J``. Where ``settled`` (N,) is set, actuator ``i``'s gradient path is kept
        only where the critic prefers its other force, ``J(x, u with u_i -> -u_i) < J(x, u)``: the
        greedy (perceptron) reading of Eq. (18) for a trial whose flips have stopped."""
        ctrl, params = self.controller, {"critic": pc, "actor": pa}
        u = ctrl.action(x, params)
        one = u.shape[-1] == 1  # one actuator: masking u's path is masking J_a's, and J_a is J(x, u)
        if settled is not None and not one:
            u = torch.where(
                self._prefers_other(x, u.detach(), params) | ~settled.view(-1, 1, 1), u, u.detach()
            )
        J_a = ctrl.J(x, u, params)
        if settled is not None and one:
            keep = self._prefers_other(x, u.detach(), params, J_a.detach())[..., 0] | ~settled.view(-1, 1)
            J_a = torch.where(keep, J_a, J_a.detach())
        return (0.5 * J_a**2).mean(1).sum(), J_a.detach()

    def _prefers_other(self, x: torch.Tensor, u: torch.Tensor, params: dict, J=None) -> torch.Tensor:
        """``(N, *batch, m)``: whether the critic scores actuator ``i``'s other force below ``u``'s;
        ``J``: ``J(x, u)`` where the caller has it already."""
        with torch.no_grad():
            J = self.controller.J(x, u, params) if J is None else J
            m = u.shape[-1]
            other = torch.eye(m, dtype=torch.bool, device=u.device)
            return torch.stack(
                [self.controller.J(x, torch.where(other[i], -u, u), params) < J for i in range(m)], -1
            )

    @staticmethod
    def _sgd(params, grads, lr, diverged, hold=None):
        """``W <- W - lr dE/dW`` per learner (Eq. 16, 18); learners where ``hold`` is set keep their
        weights, and a learner whose new weights are not finite keeps its old ones and is marked."""
        dtype = next(iter(params.values())).dtype
        keep, lr = (~diverged).to(dtype), lr.to(dtype)
        # one step size for all, or one per learner (a schedule per trial)
        rate = (lambda p: lr) if lr.dim() == 0 else (lambda p: _per_learner(lr, p))  # noqa: E731
        new = {k: p - rate(p) * grads[k] * _per_learner(keep, p) for k, p in params.items()}
        finite = torch.stack([w.reshape(w.shape[0], -1).isfinite().all(1) for w in new.values()]).all(0)
        if hold is not None:
            finite = finite | hold
        diverged = diverged | ~finite
        frozen = diverged if hold is None else diverged | hold
        return {k: torch.where(_per_learner(frozen, p), p, new[k]) for k, p in params.items()}, diverged
