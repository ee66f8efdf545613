"""Dataclass schemas for the Hydra configs under ``conf/``, validated before any work starts.

``validate(dict)`` turns a composed config into a ``Config``: unknown fields, wrong types and values
out of range raise ``ConfigError`` with one line naming the field, the value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from typing import Any

from slvsc_torch.control.actor import ACTORS
from slvsc_torch.control.critic import CRITICS
from slvsc_torch.control.omega import GRADIENTS, OUTPUTS
from slvsc_torch.learning.adhdp import ACTOR_LOSSES, BELLMAN, CRITIC_RULES
from slvsc_torch.plants import INTEGRATORS, PLANTS
from slvsc_torch.plants.cartpole import EQUATIONS

DEVICES = ("cpu", "cuda")
LINEAR_CRITICS = ("linear", "linear_xu", "quadratic")  # linear in one weight tensor: RLS-TD applies
DTYPES = ("float32", "float64")
# whether the learning and evaluation steps run through torch.compile: "auto" compiles when the run is
# long enough to repay the compile (slvsc_torch.runner.COMPILE_MIN_LEARNER_STEPS), "always", "never"
COMPILE = ("auto", "always", "never")


class ConfigError(ValueError):
    """A config value that is not allowed; the message is one line for the user."""


@dataclass
class PlantConfig:
    name: str = "cartpole"  # plant, one of slvsc_torch.plants.PLANTS
    equations: str = "barto"  # "barto" (correct), "printed" (paper's Eq. 19 as printed) or "florian"
    integrator: str = "euler"  # "euler", "semi_implicit" or "rk4"
    substeps: int = 1  # integrator steps per sampling period
    tau: float = 0.02  # sampling period of Eq. (7c), s
    g: float = 9.8  # gravity, m/s^2
    m_c: float = 1.0  # cart mass, kg
    m: float = 0.1  # pole mass, kg
    l: float = 0.5  # half pole length, m
    mu_c: float = 0.0005  # cart-on-track friction coefficient
    mu_p: float = 0.000002  # pole-on-cart friction coefficient
    force_mag: float = 10.0  # bang-bang force magnitude |F|, N (Section 5.2)

    def check(self) -> None:
        _one_of("plant.name", self.name, PLANTS)
        _one_of("plant.equations", self.equations, EQUATIONS)
        _one_of("plant.integrator", self.integrator, INTEGRATORS)
        _at_least("plant.substeps", self.substeps, 1)
        for name in ("tau", "g", "m_c", "m", "l", "force_mag"):
            _positive(f"plant.{name}", getattr(self, name))
        for name in ("mu_c", "mu_p"):
            _non_negative(f"plant.{name}", getattr(self, name))


@dataclass
class SurfaceConfig:
    c0: float = 10.0  # slope of the sliding surface s = c0 x1 + x2, Eq. (3) (the paper's "k")
    # band of Eq. (5), per coordinate; the paper's (2, 24) lets the cart drift (docs/results.md)
    delta: list[float] = field(default_factory=lambda: [2.0, 12.0])

    def check(self, n_coords: int) -> None:
        _positive("surface.c0", self.c0)
        _per_component("surface.delta", self.delta, n_coords, "generalized coordinate", _positive)


@dataclass
class CriticConfig:
    name: str = "linear"  # "linear" (RBF(s) x (1, u)), "linear_xu", "quadratic", "raw" (paper-literal), "mlp"
    centers: int = 9  # RBF centers per sliding coordinate ("linear")
    span: float = 2.5  # RBF grid covers z = s/delta in [-span, span] ("linear")
    hidden: int = 6  # hidden tanh units ("mlp")
    init_std: float = 0.1  # initial weights ~ N(0, init_std^2)
    cycles: int = 1  # critic updates per sampling step ("sgd")
    bellman: str = "semi_gradient"  # "semi_gradient" (target held fixed) or "residual" (both terms)
    rule: str = "sgd"  # "sgd": Eq. (16) gradient steps; "rls": recursive least-squares TD (linear critics)
    rls_p0: float = 1.0  # "rls": initial inverse-correlation matrix P_0 = rls_p0 I
    rls_forget: float = 1.0  # "rls": forgetting factor in (0, 1]; 1 keeps every transition
    replay: int = 0  # per-learner buffer of transitions already seen (0: the current one only)
    replay_batch: int = 32  # transitions per update when replay > 0 (the current one included)

    def check(self) -> None:
        _one_of("critic.name", self.name, CRITICS)
        _model_checks("critic", self)
        _one_of("critic.bellman", self.bellman, BELLMAN)
        _one_of("critic.rule", self.rule, CRITIC_RULES)
        if self.rule == "rls" and self.name not in LINEAR_CRITICS:
            raise ConfigError(
                f"critic.rule='rls' is not allowed with critic.name={self.name!r}; allowed with: "
                f"{sorted(LINEAR_CRITICS)}"
            )
        _positive("critic.rls_p0", self.rls_p0)
        if not 0.0 < self.rls_forget <= 1.0:
            raise ConfigError(f"critic.rls_forget={self.rls_forget!r} is not allowed; it must be in (0, 1]")
        _non_negative("critic.replay", self.replay)
        _at_least("critic.replay_batch", self.replay_batch, 1)


@dataclass
class ActorConfig:
    # "surface" (s), "linear" (RBF(s)), "raw" (paper-literal x), "mlp" or "greedy" (Eq. 14)
    name: str = "surface"
    output: str = "bang_bang"  # "bang_bang" (Section 5.2 clamp to +/-F) or "tanh" (F tanh v)
    gradient: str = "tanh"  # straight-through surrogate through the clamp: "tanh" or "identity"
    centers: int = 7
    span: float = 3.0
    hidden: int = 6
    init_std: float = 0.1
    cycles: int = 1  # action-model updates per sampling step
    loss: str = "half_square"  # E_a = J^2 / 2 (Eq. 17) or "J"
    explore: float = 0.05  # probability of flipping the applied force, during learning only
    update_on_failure: bool = False  # also update the action model on the step that fails (the paper's)

    def check(self) -> None:
        _one_of("actor.name", self.name, [*ACTORS, "greedy"])
        _one_of("actor.output", self.output, OUTPUTS)
        _one_of("actor.gradient", self.gradient, GRADIENTS)
        _model_checks("actor", self)
        _one_of("actor.loss", self.loss, ACTOR_LOSSES)
        if not 0.0 <= self.explore <= 1.0:
            raise ConfigError(f"actor.explore={self.explore!r} is not allowed; it must be in [0, 1]")


@dataclass
class FailureConfig:
    # |x_i| beyond limits[i] ends a trial (null: no limit); Barto et al.: 12 deg and 2.4 m
    limits: list[float | None] = field(default_factory=lambda: [math.radians(12.0), 2.4, None, None])
    cost: float | None = 10.0  # Bellman target of a failed step; null: no terminal (paper silent)

    def check(self, state_dim: int) -> None:
        def limit(name, value):  # a number > 0, or null for no limit
            if value is not None:
                _positive(name, value)

        _per_component("failure.limits", self.limits, state_dim, "state component (a number or null)", limit)
        if self.cost is not None:
            _non_negative("failure.cost", self.cost)


@dataclass
class InitConfig:
    # initial (and restart) states uniform in [-w, w] per component: theta0 ~ U[-0.1, 0.1] rad
    half_width: list[float] = field(default_factory=lambda: [0.1, 0.0, 0.0, 0.0])

    def check(self, state_dim: int, prefix: str = "init") -> None:
        _per_component(f"{prefix}.half_width", self.half_width, state_dim, "state component", _non_negative)


@dataclass
class EvalConfig:
    episodes: int = 10  # fresh episodes per learner after freezing
    episode_s: float = 60.0  # length of each episode, s
    settle_s: float = 10.0  # |theta| <= theta_band is required for t >= settle_s
    theta_band: float = 0.1  # rad (Figure 2's +/-0.1 rad)
    half_width: list[float] | None = None  # initial states; null: same as init.half_width

    def check(self, state_dim: int) -> None:
        _at_least("eval.episodes", self.episodes, 1)
        _positive("eval.episode_s", self.episode_s)
        _non_negative("eval.settle_s", self.settle_s)
        if self.settle_s >= self.episode_s:
            raise ConfigError(
                f"eval.settle_s={self.settle_s!r} is not allowed; it must be < eval.episode_s "
                f"({self.episode_s!r})"
            )
        _positive("eval.theta_band", self.theta_band)
        if self.half_width is not None:
            InitConfig(list(self.half_width)).check(state_dim, prefix="eval")


@dataclass
class LogConfig:
    every_steps: int = 10  # TensorBoard scalars every this many sampling steps
    tensorboard: bool = True
    progress: bool = True  # progress bar (shown only on a terminal)

    def check(self) -> None:
        _at_least("log.every_steps", self.every_steps, 1)


@dataclass
class CheckpointConfig:
    every_s: float = 10.0  # periodic checkpoint every this many seconds of plant time

    def check(self) -> None:
        _positive("checkpoint.every_s", self.every_s)


@dataclass
class Config:
    seed: int = 0  # every random draw derives from (seed, learner, counter); see slvsc_torch.rng
    learners: int = 1000  # independent learners trained at once
    device: str = "cpu"  # "cpu" or "cuda"
    dtype: str = "float32"  # "float32" or "float64"
    threads: int = 1  # torch intra-op threads (see README: one per job in parallel sweeps)
    gamma: float = 0.95  # discount factor of Eq. (6), 0 < gamma < 1 (Section 5.2: 0.95)
    learn_s: float = 30.0  # seconds of plant time of online learning (Section 5.2: 30 s)
    learning: bool = True  # false: weights stay at their initial values (the untrained baseline)
    lr_critic: float = 0.03  # l_c of Eq. (16)
    lr_actor: float = 0.03  # l_a of Eq. (18)
    resume: str | None = None  # checkpoint to continue from
    # torch.compile the learning and evaluation steps: "auto" (when the run is long enough to repay it),
    # "always" or "never" (eager; the same numbers to round-off)
    compile: str = "auto"
    plant: PlantConfig = field(default_factory=PlantConfig)
    surface: SurfaceConfig = field(default_factory=SurfaceConfig)
    critic: CriticConfig = field(default_factory=CriticConfig)
    actor: ActorConfig = field(default_factory=ActorConfig)
    failure: FailureConfig = field(default_factory=FailureConfig)
    init: InitConfig = field(default_factory=InitConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    log: LogConfig = field(default_factory=LogConfig)
    checkpoint: CheckpointConfig = field(default_factory=CheckpointConfig)

    def check(self) -> None:
        _non_negative("seed", self.seed)
        _at_least("learners", self.learners, 1)
        _one_of("device", self.device, DEVICES)
        _one_of("dtype", self.dtype, DTYPES)
        _at_least("threads", self.threads, 1)
        if not 0.0 < self.gamma < 1.0:
            raise ConfigError(f"gamma={self.gamma!r} is not allowed; it must satisfy 0 < gamma < 1")
        _positive("learn_s", self.learn_s)
        _positive("lr_critic", self.lr_critic)
        _positive("lr_actor", self.lr_actor)
        _one_of("compile", self.compile, COMPILE)
        self.plant.check()
        n_coords = PLANTS[self.plant.name].n_coords
        self.surface.check(n_coords)
        self.critic.check()
        self.actor.check()
        self.failure.check(2 * n_coords)
        self.init.check(2 * n_coords)
        self.eval.check(2 * n_coords)
        self.log.check()
        self.checkpoint.check()


# --- helpers ---------------------------------------------------------------------------------
def _one_of(name: str, value: Any, allowed) -> None:
    if value not in allowed:
        raise ConfigError(f"{name}={value!r} is not known; allowed: {sorted(allowed)}")


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{name}={value!r} is not allowed; it must be a finite number > 0")


def _non_negative(name: str, value: float) -> None:
    if not (math.isfinite(value) and value >= 0):
        raise ConfigError(f"{name}={value!r} is not allowed; it must be a finite number >= 0")


def _at_least(name: str, value: int, low: int) -> None:
    if value < low:
        raise ConfigError(f"{name}={value!r} is not allowed; it must be an integer >= {low}")


def _per_component(name: str, values: list, n: int, what: str, check_each) -> None:
    if len(values) != n:
        raise ConfigError(
            f"{name}={values!r} is not allowed; it needs one value per {what} ({n} for this plant)"
        )
    for i, v in enumerate(values):
        check_each(f"{name}[{i}]", v)


def _model_checks(prefix: str, cfg) -> None:
    _at_least(f"{prefix}.centers", cfg.centers, 2)
    _positive(f"{prefix}.span", cfg.span)
    _at_least(f"{prefix}.hidden", cfg.hidden, 1)
    _non_negative(f"{prefix}.init_std", cfg.init_std)
    _at_least(f"{prefix}.cycles", cfg.cycles, 1)


def _coerce(name: str, value: Any, tp: Any) -> Any:
    """Check ``value`` against the annotation ``tp`` (ints accepted for floats)."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _coerce(name, value, inner[0])
    if origin is list:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{name}={value!r} is not allowed; it must be a list")
        (item,) = typing.get_args(tp)
        return [_coerce(f"{name}[{i}]", v, item) for i, v in enumerate(value)]
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, name)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{name}={value!r} is not allowed; it must be true or false")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{name}={value!r} is not allowed; it must be an integer")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{name}={value!r} is not allowed; it must be a number")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name}={value!r} is not allowed; it must be a string")
        return value
    raise TypeError(f"unsupported annotation {tp!r} for {name}")


def _build(cls, data: Any, prefix: str = ""):
    if not isinstance(data, dict):
        raise ConfigError(f"{prefix or 'config'}={data!r} is not allowed; it must be a mapping")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    for key in data:
        if key not in names:
            where = f"{prefix}.{key}" if prefix else key
            raise ConfigError(f"unknown config field {where!r}; allowed here: {names}")
    kwargs = {k: _coerce(f"{prefix}.{k}" if prefix else k, data[k], hints[k]) for k in names if k in data}
    return cls(**kwargs)


def validate(data: dict) -> Config:
    """A checked ``Config`` from a plain dict (e.g. ``OmegaConf.to_container(cfg, resolve=True)``)."""
    cfg = _build(Config, data)
    cfg.check()
    return cfg


def to_dict(cfg: Config) -> dict:
    """The config as plain data (for checkpoints, metrics and TensorBoard)."""
    return dataclasses.asdict(cfg)
