"""Dataclass schemas for the Hydra configs under ``conf/``, validated before any work starts.

The schemas are registered in Hydra's ConfigStore (``register_configs``, group ``schema``).
``parse(dict)`` merges a composed config onto them with OmegaConf, which does the type checking and
the rejection of unknown keys; the range rules below (``check``) do the rest. The checks that need the
plant and the models built are ``slvsc_torch.build.check``'s (``build.validate`` runs both, and
``build.compose`` composes ``conf/`` first). Every mistake raises ``ConfigError`` with one line naming
the field, the value and what is allowed.

Plants, critics and action models are ``_target_`` entries (``plant``, ``critic.model``,
``actor.model``) built with ``hydra.utils.instantiate``, so that any class plugs in, the project's or
a user's: a plant is a subclass of ``slvsc_torch.plants.EulerLagrangePlant``, a model a
``slvsc_torch.control.learner_module.LearnerModule`` whose first constructor argument is the number of
learners. The sizes a model may ask for by name (``dim`` = n coordinates, ``state_dim`` = 2n,
``n_inputs`` = m actuators) come from the plant.
"""

from __future__ import annotations

import copy
import dataclasses
import importlib
import json
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from slvsc_torch.control.features import CENTERS, SPAN
from slvsc_torch.control.output_map import GRADIENTS, OUTPUTS
from slvsc_torch.errors import ConfigError, first_line
from slvsc_torch.errors import at_least as _at_least
from slvsc_torch.errors import at_most as _at_most
from slvsc_torch.errors import non_negative as _non_negative
from slvsc_torch.errors import one_of as _one_of
from slvsc_torch.errors import positive as _positive
from slvsc_torch.io.checkpoint import CheckpointError
from slvsc_torch.learning.adhdp import ADHDPSettings, config_path
from slvsc_torch.noise import Noise

RULE = ADHDPSettings()  # the learning rule's settings at their defaults: the schema's defaults below

# The most learners one job trains: 2**20, 16 times the largest run the docs measure (65,536). At
# the default models (162 critic weights, 2 action weights) a learner's weights, their gradients and
# its evaluation episodes take a few kB, so 2**20 learners take a few GB, about what one GPU or host
# holds; more belong in a sweep of jobs (seeds). A larger model meets build.MAX_WEIGHTS first.
MAX_LEARNERS = 2**20
DEVICES = ("cpu", "cuda")
DTYPES = ("float32", "float64")
# whether the learning and evaluation steps run through torch.compile: "auto" compiles when the run is
# long enough to repay the compile (slvsc_torch.build.COMPILE_MIN_LEARNER_STEPS), "always", "never"
COMPILE = ("auto", "always", "never")
STARTS = ("bump", "random")  # actor.start
# the entries built by hydra.utils.instantiate, and the base class each must derive from
TARGETS = {
    "plant": "slvsc_torch.plants.base.EulerLagrangePlant",
    "critic.model": "slvsc_torch.control.learner_module.LearnerModule",
    "actor.model": "slvsc_torch.control.learner_module.LearnerModule",
    "rule": "slvsc_torch.learning.rule.LearningRule",
}


def _target(cls: str, **kwargs) -> Any:
    return field(default_factory=lambda: {"_target_": cls, **kwargs})


@dataclass
class SurfaceConfig:
    # slope of the sliding surface s = c0 x1 + x2, Eq. (3) (the paper's "k"), and the band of Eq. (5)
    # per coordinate. Each null is filled on its own (build.resolve_surface): from the plant's
    # tuned_surface (the cart-pole's: c0 = 10, delta = (2, 12); the paper's (2, 24) lets the cart
    # drift, docs/results.md), or for a plant without one from its spec (control/surface.py,
    # surface_from_spec; a delta derived there is derived for the c0 in use). c0 is one number (the
    # paper's) or a list of one slope per coordinate (control/surface.py, slope)
    c0: Any = None
    delta: list[float] | None = None


@dataclass
class CriticConfig:
    # J(x, u; Wc): a LearnerModule; rbf (RBF(s) x (1, u)), rbf_xu, quadratic, raw (paper), mlp, si_wang
    model: dict[str, Any] = _target(
        "slvsc_torch.control.critic.RBFCritic", centers=CENTERS, span=SPAN, linear_inputs=0
    )
    init_std: float = RULE.critic_init_std  # initial weights ~ N(0, init_std^2)
    cycles: int = RULE.critic_cycles  # critic updates per sampling step, on the same transition


@dataclass
class ActorConfig:
    # u(x; Wa): a LearnerModule (surface, linear, raw, mlp), or null: greedy argmin_u J (Eq. 14)
    model: dict[str, Any] | None = _target("slvsc_torch.control.actor.SurfaceActor")
    output: str = "bang_bang"  # "bang_bang" (Section 5.2 clamp to +/-F) or "tanh" (F tanh v)
    gradient: str = "tanh"  # straight-through surrogate through the clamp: "tanh" or "identity"
    init_std: float = RULE.actor_init_std
    # where the weights start: "bump", at the bump test's decoupling law on a fully actuated plant
    # (build.actor_start; the random draw elsewhere), or "random", N(0, init_std^2) everywhere
    start: str = "bump"
    cycles: int = RULE.actor_cycles  # action-model updates per sampling step, on the same transition
    explore: float = RULE.actor_explore  # probability of flipping an applied force, during learning only
    explore_s: float | None = RULE.actor_explore_s  # flips this long into a trial, then greedy (null: all)
    update_on_failure: bool = RULE.actor_update_on_failure  # also update on the failing step (the paper's)


@dataclass
class FailureConfig:
    # Bellman target of a failed step; null: no terminal cost (the paper is silent)
    cost: float | None = RULE.failure_cost


@dataclass
class NoiseConfig:
    # Si and Wang's (2001) noise conditions (slvsc_torch/noise.py), while learning and evaluating
    actuator_uniform: float = 0.0  # force a (1 + e), e ~ U[-r, r]: a fraction of the force
    sensor_uniform: float = 0.0  # reading x_i (1 + e), e ~ U[-r, r]: a fraction of each state
    sensor_gaussian_var: float = 0.0  # reading x_i (1 + e), e ~ N(0, var)


@dataclass
class EvalConfig:
    episodes: int = 10  # fresh episodes per learner after freezing
    episode_s: float = 60.0  # length of each episode, s
    settle_s: float = 10.0  # the plant's target_band is required for t >= settle_s
    half_width: list[float] | None = None  # initial states; null: the plant's init_half_width


PROTOCOLS = ("frozen", "trials")


@dataclass
class ProtocolConfig:
    # "frozen": learn for learn_s, freeze, run the eval episodes (eval.*); "trials": Si and Wang's
    # (2001) protocol, learning online until one trial lasts balance_steps (slvsc_torch/evaluation/trials.py)
    name: str = "frozen"
    balance_steps: int = 6000  # "trials": steps one trial must last (6000 = 120 s at 0.02 s, Si's code)
    max_trials: int = 1000  # "trials": a learner fails once this many trials have failed
    max_s: float | None = None  # "trials": plant time after which the run stops (null: no cap)


@dataclass
class LogConfig:
    every_steps: int = 10  # TensorBoard scalars every this many sampling steps
    tensorboard: bool = True
    progress: bool = True  # progress bar (shown only on a terminal)
    figure: bool = True  # Figure 2 (states.png, and in TensorBoard); sweeps may skip it


@dataclass
class CheckpointConfig:
    every_s: float = 10.0  # periodic checkpoint every this many seconds of plant time


@dataclass
class Config:
    seed: int = 0  # every random draw derives from (seed, learner, counter); see slvsc_torch.rng
    learners: int = 1000  # independent learners trained at once
    device: str = "cpu"  # "cpu" or "cuda"
    dtype: str = "float32"  # "float32" or "float64"
    threads: int = 1  # torch intra-op threads (see README: one per job in parallel sweeps)
    gamma: float = RULE.gamma  # discount factor of Eq. (6), 0 < gamma < 1 (Section 5.2: 0.95)
    learn_s: float = 30.0  # seconds of plant time of online learning (Section 5.2: 30 s)
    learning: bool = True  # false: weights stay at their initial values (the untrained baseline)
    lr_critic: float = RULE.lr_critic  # l_c of Eq. (16)
    lr_actor: float = RULE.lr_actor  # l_a of Eq. (18)
    # a learning trial that has lasted this many seconds restarts from the start box without a failure
    # (the frozen protocol only: a trial of protocol=trials ends at a failure); null: failures only
    restart_s: float | None = RULE.restart_s
    resume: str | None = None  # checkpoint to continue from
    init_from: str | None = None  # checkpoint whose weights start this run (under this run's config)
    # torch.compile the learning and evaluation steps: "auto" (when the run is long enough to repay it),
    # "always" or "never" (eager; the same numbers to round-off)
    compile: str = "auto"
    # the plant (a _target_ entry): its spec (input_limits, failure_limits, init_half_width, target_band)
    # comes from the class, and any constructor argument given here overrides it
    plant: dict[str, Any] = _target("slvsc_torch.plants.CartPole")
    # the learning rule (a _target_ entry, conf/rule/): ADHDP, Eq. (15)-(18); its settings are the
    # fields of this config that ADHDPSettings names, its own arguments (if any) go here
    rule: dict[str, Any] = _target("slvsc_torch.learning.adhdp.ADHDP")
    surface: SurfaceConfig = field(default_factory=SurfaceConfig)
    critic: CriticConfig = field(default_factory=CriticConfig)
    actor: ActorConfig = field(default_factory=ActorConfig)
    failure: FailureConfig = field(default_factory=FailureConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    protocol: ProtocolConfig = field(default_factory=ProtocolConfig)
    log: LogConfig = field(default_factory=LogConfig)
    checkpoint: CheckpointConfig = field(default_factory=CheckpointConfig)

    def check(self) -> None:
        """The range rules OmegaConf's types do not express; one ``ConfigError`` line each. The rules
        that need the plant or the models built (their sizes, their constructors' own checks) are
        ``slvsc_torch.build.check``'s."""
        _non_negative("seed", self.seed)
        _at_least("learners", self.learners, 1)
        _at_most("learners", self.learners, MAX_LEARNERS, "(2**20; more learners belong in a sweep of jobs)")
        _one_of("device", self.device, DEVICES)
        _one_of("dtype", self.dtype, DTYPES)
        _at_least("threads", self.threads, 1)
        _positive("learn_s", self.learn_s)
        _one_of("compile", self.compile, COMPILE)
        rule_settings(self).check()  # the learning rule's fields, each by its one range rule
        a = self.actor
        _one_of("actor.output", a.output, OUTPUTS)
        _one_of("actor.gradient", a.gradient, GRADIENTS)
        _one_of("actor.start", a.start, STARTS)
        e = self.eval
        _at_least("eval.episodes", e.episodes, 1)
        _positive("eval.episode_s", e.episode_s)
        _non_negative("eval.settle_s", e.settle_s)
        if e.settle_s >= e.episode_s:
            raise ConfigError(
                f"eval.settle_s={e.settle_s!r} is not allowed; it must be < eval.episode_s ({e.episode_s!r})"
            )
        p = self.protocol
        _one_of("protocol.name", p.name, PROTOCOLS)
        _at_least("protocol.balance_steps", p.balance_steps, 1)
        _at_least("protocol.max_trials", p.max_trials, 1)
        if p.max_s is not None:
            _positive("protocol.max_s", p.max_s)
        if p.name == "trials" and self.resume:
            raise ConfigError("resume is not allowed with protocol.name='trials'; a trials run starts afresh")
        _at_least("log.every_steps", self.log.every_steps, 1)
        _positive("checkpoint.every_s", self.checkpoint.every_s)


def rule_settings(cfg: Config) -> ADHDPSettings:
    """The learning rule's settings in ``cfg``: each field read where ``config_path`` says it sits."""
    values = {}
    for f in dataclasses.fields(ADHDPSettings):
        if f.name == "noise":
            values["noise"] = noise_of(cfg)
            continue
        node = cfg
        for part in config_path(f.name).split("."):
            node = getattr(node, part)
        values[f.name] = node
    if cfg.protocol.name == "trials":  # Si and Wang's trial lasts until it fails or succeeds
        values["restart_s"] = None
    return ADHDPSettings(**values)


def noise_of(cfg: Config):
    """The ``slvsc_torch.noise.Noise`` of ``cfg.noise``."""
    return Noise(**dataclasses.asdict(cfg.noise))


def defaults_node() -> dict:
    """Every schema field at its default, without the ``_target_`` entries (the groups ``plant``,
    ``critic`` and ``actor`` give those whole, so that two classes' arguments are never merged)."""
    data = to_dict(Config())
    for key in TARGETS:
        head, _, tail = key.partition(".")
        data[head].pop(tail) if tail else data.pop(head)
    return data


def register_configs() -> None:
    """Register in Hydra's ConfigStore: ``schema`` (the typed dataclass ``Config``) and
    ``slvsc_defaults`` (its defaults as plain data, first in ``conf/config.yaml``'s defaults list, so
    that every field can be overridden on the command line). Types are checked by ``validate``, which
    merges onto ``schema``, so that a mistake is one line rather than Hydra's composition error."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    cs.store(name="schema", node=Config)
    cs.store(name="slvsc_defaults", node=defaults_node())


# --- the class a _target_ entry names (build.build_target instantiates it) ----------------------
def target_class(key: str, entry: dict) -> Any:
    """The class an entry's ``_target_`` names, checked against the kind ``key`` wants."""
    if not isinstance(entry, dict) or not isinstance(entry.get("_target_"), str):
        raise ConfigError(f"{key}={entry!r} is not allowed; it needs a _target_ naming a class")
    try:
        module, _, name = entry["_target_"].rpartition(".")
        cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError):
        raise ConfigError(
            f"{key}._target_={entry['_target_']!r} cannot be imported; it must name module.ClassName "
            "of an importable module"
        ) from None
    module, _, name = TARGETS[key].rpartition(".")
    base = getattr(importlib.import_module(module), name)
    if not (isinstance(cls, type) and issubclass(cls, base)):
        raise ConfigError(
            f"{key}._target_={entry['_target_']!r} is not allowed; it must name a subclass of {base.__name__}"
        )
    return cls


# --- validation -------------------------------------------------------------------------------
def parse(data: dict) -> Config:
    """A ``Config`` from a plain dict (e.g. ``OmegaConf.to_container(cfg, resolve=True)``), typed by
    OmegaConf and checked by its range rules; ``slvsc_torch.build.validate`` adds the checks that
    build the plant and the models."""
    if not isinstance(data, dict):
        raise ConfigError(f"config={data!r} is not allowed; it must be a mapping")
    data = copy.deepcopy(data)
    entries = {}  # _target_ entries replace the schema's default whole (no merge of two classes' arguments)
    for key in TARGETS:
        head, _, tail = key.partition(".")
        node = data.get(head)
        if tail and isinstance(node, dict) and tail in node:
            entries[key] = node.pop(tail)
        elif not tail and head in data:
            entries[key] = data.pop(head)
    try:
        merged = OmegaConf.merge(OmegaConf.structured(Config), data)
        for key, value in entries.items():
            OmegaConf.update(merged, key, value, merge=False)
        cfg = cast(Config, OmegaConf.to_object(merged))  # a structured Config's object is a Config
    except OmegaConfBaseException as exc:
        raise ConfigError(_one_line(exc)) from None
    cfg.check()
    return cfg


# --- composing --------------------------------------------------------------------------------
# the Hydra configs of a source checkout: the folder scripts/train.py reads (config_path="../conf")
CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


def compose_data(
    overrides: Sequence[str] = (), config_dir: str | None = None, config_name: str = "config"
) -> dict:
    """What ``slvsc_torch.build.compose`` validates: the composed config as plain, resolved data (no
    ``hydra`` node), for configs with keys beyond the schema (``evaluate``'s ``checkpoint``,
    ``+controller=lqr``)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.errors import HydraException

    folder = CONF_DIR if config_dir is None else Path(config_dir).resolve()
    try:
        with initialize_config_dir(config_dir=str(folder), version_base="1.3"):
            cfg = hydra_compose(config_name=config_name, overrides=list(overrides))
        data = cast(dict, OmegaConf.to_container(cfg, resolve=True))  # a composed DictConfig: a dict
    except OmegaConfBaseException as exc:
        raise ConfigError(_one_line(exc)) from None
    except HydraException as exc:
        raise ConfigError(_hydra_line(exc)) from None
    data.pop("hydra", None)
    return data


def _hydra_line(exc: Exception) -> str:
    """Hydra's composition error in one line: the override it names and what is allowed."""
    lines = [line.strip() for line in str(exc).strip().splitlines() if line.strip()]
    if not lines:
        return type(exc).__name__
    head, rest = lines[0].rstrip("."), lines[1:]
    if rest and rest[0].startswith("Available options in"):
        options = []
        for line in rest[1:]:
            if line.startswith("Config search path"):
                break
            options.append(line)
        missing = re.search(r"Could not find '(.+)/([^/']+)'", head)
        if missing:
            return f"{missing.group(1)}={missing.group(2)!r} is not known; allowed: {options}"
        return f"{head}; allowed: {options}"
    unknown = re.fullmatch(r"Could not override '([\w.]+)'", head)
    inner = getattr(exc.__cause__, "full_key", None)
    if unknown and inner not in (None, unknown.group(1)):  # a mapping value merges into the entry there
        return (
            f"{head}: {inner} is not a key of the entry the value merges into; select another entry "
            "with its group (plant=..., critic=..., actor=...)"
        )
    if unknown and unknown.group(1).rpartition(".")[0] in ("", *_SECTIONS):
        return _unknown_field(unknown.group(1))  # a schema field: a '+' (Hydra's advice) cannot add it
    if rest and not rest[0].startswith(("See https", "Config search path")):
        return f"{head}: {rest[0][:1].lower()}{rest[0][1:]}"
    return head


def _one_line(exc: OmegaConfBaseException) -> str:
    key = getattr(exc, "full_key", None) or "config"
    first = first_line(exc)
    if "not in" in first or "Key '" in first:
        return _unknown_field(key)
    value = getattr(exc, "value", None)
    shown = f"={value!r}" if value is not None else ""
    return f"{key}{shown} is not allowed: {first}"


def _unknown_field(key: str) -> str:
    parent = key.rpartition(".")[0]
    node = _SECTIONS.get(parent) if parent else Config
    allowed = [f.name for f in dataclasses.fields(node)] if node else []
    return f"unknown config field {key!r}; allowed here: {allowed}"


_SECTIONS = {
    "surface": SurfaceConfig,
    "critic": CriticConfig,
    "actor": ActorConfig,
    "failure": FailureConfig,
    "noise": NoiseConfig,
    "eval": EvalConfig,
    "protocol": ProtocolConfig,
    "log": LogConfig,
    "checkpoint": CheckpointConfig,
}


def to_dict(cfg: Config) -> dict:
    """The config as plain data (for checkpoints, metrics and TensorBoard)."""
    return dataclasses.asdict(cfg)


register_configs()


# --- continuing a run: the checkpoint's config and the user's overrides -------------------------
# Fields that may differ between a checkpoint and the run that continues or evaluates it.
RESUMABLE = ("resume", "learn_s", "eval", "log", "checkpoint", "device", "threads", "compile")
SHAPE_FIELDS = ("plant._target_", "critic.model", "actor.model", "learners")


def _get(d: dict, dotted: str):
    for part in dotted.split("."):
        d = d[part]
    return d


def check_compatible(saved: dict, wanted: dict, path: str, allowed=RESUMABLE) -> None:
    """A checkpoint trained on another plant or model shape than ``wanted`` is one clear error."""
    for key in SHAPE_FIELDS:
        a, b = _get(saved, key), _get(wanted, key)
        if a != b and key.split(".")[0] not in allowed:
            raise CheckpointError(
                f"checkpoint={path!r} was trained with {key}={a!r} but the config asks for {key}={b!r}"
            )


def merge_overrides(saved: dict, composed: dict, explicit: list[str], allowed=None) -> dict:
    """The checkpoint's config with the user's explicit overrides (top-level keys or dotted paths)."""
    merged = json.loads(json.dumps(saved))
    for key in explicit:
        head, _, rest = key.partition(".")
        if head not in composed:
            continue
        if allowed is not None and head not in allowed and _get(saved, key) != _get(composed, key):
            raise ConfigError(
                f"{key}={_get(composed, key)!r} differs from the checkpoint's {_get(saved, key)!r}; "
                f"only {list(allowed)} may change when continuing a run"
            )
        if not rest:
            merged[head] = composed[head]
        else:
            node = merged
            parts = key.split(".")
            for p in parts[:-1]:
                node = node[p]
            node[parts[-1]] = _get(composed, key)
    return merged
