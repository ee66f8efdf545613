"""From a validated ``Config`` to plant, controller, learning rule and trainer; and back from a
checkpoint's description of its controller to a frozen controller, without the run's config."""

from __future__ import annotations

import inspect
import os
import re
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch

from slvsc_torch.compiling import compiled_marker
from slvsc_torch.config import (
    Config,
    ConfigError,
    SurfaceConfig,
    compose_data,
    noise_of,
    parse,
    rule_settings,
    target_class,
    to_dict,
)
from slvsc_torch.control import OutputMap, SelfLearningController
from slvsc_torch.control.controller import FrozenController
from slvsc_torch.control.features import SPAN
from slvsc_torch.control.learner_module import LearnerModule, model_sizes
from slvsc_torch.control.surface import decoupling_law, input_scale_from_spec, surface_from_spec
from slvsc_torch.errors import first_line, non_negative, positive
from slvsc_torch.evaluation.protocol import EvalResult, evaluate
from slvsc_torch.io.checkpoint import CheckpointError, load_checkpoint
from slvsc_torch.learning.rule import LearningRule
from slvsc_torch.learning.trainer import Trainer
from slvsc_torch.plants.base import EulerLagrangePlant
from slvsc_torch.rng import STREAM_ACTOR_INIT, STREAM_CRITIC_INIT

# ``compile="auto"``: a run compiles its steps when inductor's cache already holds them (a marker that a
# compile of this config's graphs completed, ``compiling.compiled_marker``) and the run has at least
# WARM_MIN_LEARNER_STEPS (set when a warm compile took seconds; the saved step now loads in a fraction
# of one, docs/speed.md), or when it is so
# long that even a compile from cold (a minute or more on a CPU) pays: COLD_MIN_LEARNER_STEPS. Otherwise
# it runs eagerly, and a run that would have compiled from a warm cache starts a background process
# that compiles its graphs for the next run (``python -m slvsc_torch.warm``). docs/speed.md measures
# the choice; an eager and a compiled run agree in their statistics, not bit for bit, and metrics.json
# says which ran (``compiled``).
WARM_MIN_LEARNER_STEPS = 1_000_000
COLD_MIN_LEARNER_STEPS = 50_000_000

# The most weights (critic and action model, all learners) one job holds: 2**30. A learning step keeps
# the weights, their gradients and the new weights (more in the inner cycles' loop), so 2**30 weights
# are 12 GiB and more in float32, twice that in float64: about what one GPU or host holds beside the
# rest. The default on the triple link (13,122 critic weights) allows about 80,000 learners; the
# cart-pole's default (164 weights) meets config.MAX_LEARNERS first.
MAX_WEIGHTS = 2**30


def use_compile(cfg: Config, learner_steps: int) -> bool:
    """Whether ``cfg.compile`` asks for the compiled step for a run of ``learner_steps``."""
    if cfg.compile == "auto":
        if learner_steps >= COLD_MIN_LEARNER_STEPS:
            return True
        return learner_steps >= WARM_MIN_LEARNER_STEPS and compiled_marker(graph_key(cfg)).exists()
    return cfg.compile == "always"


# fields that enter the compiled graphs as tensors or not at all: runs that differ only in them, or in
# the plant's physical parameters, share their graphs (whether the failure cost is set and whether
# exploration is on change a graph, and stay in the key)
_VALUES = ("seed", "gamma", "lr_critic", "lr_actor", "learn_s", "resume", "init_from", "compile", "log",
           "checkpoint", "protocol")  # fmt: skip
_SET_OR_NOT = (("failure", "cost"), ("actor", "explore_s"))
_TOP_SET_OR_NOT = ("restart_s",)


def graph_key(cfg: Config) -> dict:
    """What the learning and evaluation graphs of ``cfg`` depend on (the compiled-marker's key)."""
    d = to_dict(cfg)
    for k in _VALUES:
        d.pop(k, None)
    for group, k in _SET_OR_NOT:
        d[group][k] = d[group][k] is not None
    for k in _TOP_SET_OR_NOT:
        d[k] = d[k] is not None
    d["actor"]["explore"] = d["actor"]["explore"] > 0
    d["actor"].pop("start", None)  # the initial weights are values of the state
    d["noise"] = sorted(k for k, v in d["noise"].items() if v)
    d["eval"] = {"episodes": d["eval"]["episodes"], "half_width": d["eval"]["half_width"]}
    plant = target_class("plant", cfg.plant)
    if issubclass(plant, EulerLagrangePlant):  # the physical parameters are tensors of the state
        for name in plant.parameter_names():
            d["plant"].pop(name, None)
    return d


def warm_in_background(cfg: Config) -> None:
    """Compile ``cfg``'s graphs into inductor's cache in a detached, low-priority process."""
    import json
    import subprocess
    import sys

    marker = compiled_marker(graph_key(cfg))
    try:  # one warmer per graph at a time
        marker.parent.mkdir(parents=True, exist_ok=True)
        lock = marker.with_suffix(".lock")
        if lock.exists() and time.time() - lock.stat().st_mtime < 3600:
            return
        lock.write_text(str(os.getpid()))
    except OSError:
        return
    cmd = [sys.executable, "-m", "slvsc_torch.warm", json.dumps(to_dict(cfg))]
    subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                     start_new_session=True, preexec_fn=lambda: os.nice(19))  # fmt: skip


# --- validating: the checks that build the plant and the models -------------------------------
def validate(data: dict) -> Config:
    """A checked ``Config`` from a plain dict (e.g. ``OmegaConf.to_container(cfg, resolve=True)``):
    the schema and its range rules (``config.parse``), then ``check``."""
    return check(parse(data))


def compose(
    overrides: Sequence[str] = (), config_dir: str | None = None, config_name: str = "config"
) -> Config:
    """The checked ``Config`` that ``scripts/train.py OVERRIDES`` runs: Hydra composes ``config_name``
    from ``config_dir`` (default ``conf/``) with the command-line ``overrides`` (``["critic=mlp",
    "seed=3"]``), then ``validate``. Every mistake, in an override or a value, is one ``ConfigError``
    line naming it."""
    return validate(compose_data(overrides, config_dir, config_name))


def check(cfg: Config) -> Config:
    """The rules that need the plant and the models built: the per-coordinate lengths, each
    constructor's own checks, the weights of all learners (``MAX_WEIGHTS``); fills ``cfg.surface``'s
    nulls (``resolve_surface``) and returns ``cfg``. One ``ConfigError`` line each."""
    plant = build_target("plant", cfg.plant)
    n = plant.n_coords
    if cfg.surface.c0 is not None:
        _slopes("surface.c0", cfg.surface.c0, n)
    if cfg.surface.delta is not None:
        _per_component("surface.delta", cfg.surface.delta, n, "generalized coordinate", positive)
    c, a = cfg.critic, cfg.actor
    rule = target_class("rule", cfg.rule)
    args = {k: v for k, v in cfg.rule.items() if k != "_target_"}
    check_arguments = getattr(rule, "check_arguments", None)  # a rule's own settings (rule.*), if it says
    if check_arguments is not None:
        check_arguments(args)
    else:
        _known_arguments(rule, args)
    models = [build_target("critic.model", c.model, plant, extra_inputs=rule.critic_extra_inputs)]
    if a.model is not None:
        models.append(build_target("actor.model", a.model, plant))
    per_learner = sum(p.numel() for m in models for p in m.parameters())  # each built for one learner
    if cfg.learners * per_learner > MAX_WEIGHTS:
        raise ConfigError(
            f"learners={cfg.learners!r} is not allowed with {per_learner} weights per learner (the "
            f"critic, action and rule models); learners x weights must be <= 2**30 ({MAX_WEIGHTS}): "
            f"at most {MAX_WEIGHTS // per_learner} learners, or a smaller model"
        )
    if cfg.eval.half_width is not None:
        _per_component("eval.half_width", cfg.eval.half_width, 2 * n, "state component", non_negative)
    cfg.surface = SurfaceConfig(*resolve_surface(cfg, plant))
    return cfg


# what build_rule hands a rule's constructor itself: not rule.* settings
RULE_GIVEN = ("controller", "plant", "settings", "seed", "dtype")


def _known_arguments(rule: type, args: dict) -> None:
    """A rule without ``check_arguments``: each ``rule.*`` key names one of its constructor's own
    arguments (unless it takes ``**kwargs``), one line otherwise."""
    params = inspect.signature(rule).parameters.values()
    if any(p.kind == p.VAR_KEYWORD for p in params):
        return
    allowed = [p.name for p in params if p.name not in RULE_GIVEN]
    for k in args:
        if k not in allowed:
            takes = f"takes: {allowed}" if allowed else "takes none (its settings are the config's fields)"
            raise ConfigError(f"unknown config field 'rule.{k}'; {rule.__name__} {takes}")


def resolve_surface(
    cfg: Config, plant: EulerLagrangePlant | None = None
) -> tuple[float | list[float], list[float]]:
    """``(c0, delta)`` of ``cfg.surface`` with its nulls filled: each from the plant's
    ``tuned_surface`` if it has one, else derived from the plant's spec (``surface_from_spec``, with
    the critic's grid span)."""
    c0, delta = cfg.surface.c0, cfg.surface.delta
    if c0 is not None and delta is not None:
        return c0, delta
    plant = build_target("plant", cfg.plant) if plant is None else plant
    if plant.tuned_surface is not None:
        tuned_c0, tuned_delta = plant.tuned_surface
        return (tuned_c0 if c0 is None else c0), (list(tuned_delta) if delta is None else delta)
    span = cfg.critic.model.get("span", SPAN)  # a model without a grid: the RBF models' span
    try:
        c0_, delta_ = surface_from_spec(plant, float(span), c0)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    return c0_, (delta_ if delta is None else delta)


def _slopes(name: str, c0: Any, n: int) -> None:
    """``c0``: one number > 0 or a list of ``n`` of them (one per generalized coordinate)."""
    if isinstance(c0, (list, tuple)) and all(_is_number(v) for v in c0):
        _per_component(name, list(c0), n, "generalized coordinate", positive)
    elif _is_number(c0):
        positive(name, c0)
    else:
        raise ConfigError(
            f"{name}={c0!r} is not allowed; it must be a number > 0 or a list of {n} numbers > 0 "
            "(one slope per generalized coordinate)"
        )


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _per_component(name: str, values: list, n: int, what: str, check_each) -> None:
    if len(values) != n:
        raise ConfigError(
            f"{name}={values!r} is not allowed; it needs one value per {what} ({n} for this plant)"
        )
    for i, v in enumerate(values):
        check_each(f"{name}[{i}]", v)


# --- building a _target_ entry ----------------------------------------------------------------
def build_target(
    key: str,
    entry: dict,
    sized_by=None,
    n_learners: int = 1,
    extra_inputs: int = 0,
    given: dict | None = None,
):
    """Build ``entry`` with ``hydra.utils.instantiate``; a model (``sized_by`` a plant) also gets
    ``n_learners`` and the sizes its constructor names; ``given`` keyword arguments are passed as they
    are (a rule's controller, plant, settings),
    and the entry's own nested entries reach its constructor unbuilt. Any error of the constructor
    becomes one ``ConfigError`` line."""
    from hydra.utils import instantiate

    cls = target_class(key, entry)
    kwargs: dict[str, Any] = dict(given or {})
    args: tuple[int, ...] = ()
    if sized_by is not None:
        names = set(inspect.signature(cls).parameters)
        sizes = model_sizes(sized_by, extra_inputs)
        kwargs.update({k: v for k, v in sizes.items() if k in names and k not in entry})
        if "scale" in names and entry.get("scale") is None:  # Si and Wang's networks on a new plant
            try:
                kwargs["scale"] = input_scale_from_spec(sized_by) + [1.0] * extra_inputs
            except ValueError as exc:
                raise ConfigError(f"{key}.{exc}") from None
        args = (n_learners,)
    try:
        # the entry's values as plain data; ``given`` (objects) reach the constructor as they are
        return instantiate(entry, _partial_=True, _convert_="all", _recursive_=False)(*args, **kwargs)
    except Exception as exc:  # a wrong argument or value, reported by the constructor itself
        cause: BaseException = exc
        while cause.__cause__ is not None:
            cause = cause.__cause__
        reason = first_line(cause)
        if reason.startswith(f"{key}="):  # the constructor's line names its entry already
            raise ConfigError(reason) from None
        unexpected = re.search(r"unexpected keyword argument '(\w+)'", reason)
        if unexpected:
            params = inspect.signature(cls).parameters.values()
            allowed = [p.name for p in params if p.name != "n_learners" and p.kind != p.VAR_KEYWORD]
            allowed += list(getattr(cls, "SPEC_ARGS", ()))
            raise ConfigError(
                f"unknown config field '{key}.{unexpected.group(1)}'; {cls.__name__} takes: {allowed}"
            ) from None
        named = re.match(r"(?:plant\.)?(\w+)=", reason)
        if named and (named.group(1) in entry or named.group(1) in getattr(cls, "SPEC_ARGS", ())):
            raise ConfigError(f"{key}.{reason.removeprefix('plant.')}") from None
        raise ConfigError(f"{key}={_show(entry)} is not allowed: {reason}") from None


def _show(entry: dict) -> str:
    return "{" + ", ".join(f"{k}: {v!r}" for k, v in entry.items()) + "}"


def dtype_of(cfg: Config) -> torch.dtype:
    return getattr(torch, cfg.dtype)


def build_plant(cfg: Config) -> EulerLagrangePlant:
    """The plant of ``cfg.plant`` (a ``_target_`` entry), built with ``hydra.utils.instantiate``."""
    return build_target("plant", cfg.plant)


def build_controller(
    cfg: Config, plant: EulerLagrangePlant | None = None, n_learners: int | None = None, init: bool = True
) -> SelfLearningController:
    """Critic and action model for ``n_learners`` (default ``cfg.learners``), weights drawn per learner.

    The models' sizes (coordinates, states, actuators) and Omega's limits come from the plant's spec.
    """
    plant = build_plant(cfg) if plant is None else plant
    n = cfg.learners if n_learners is None else n_learners
    c, a = cfg.critic, cfg.actor
    extra = target_class("rule", cfg.rule).critic_extra_inputs  # inputs the rule feeds the critic
    critic = build_target("critic.model", c.model, plant, n, extra_inputs=extra)
    actor = None if a.model is None else build_target("actor.model", a.model, plant, n)
    ids = torch.arange(n)
    if init:
        critic.init_parameters(cfg.seed, ids, STREAM_CRITIC_INIT, c.init_std)
        if actor is not None:
            actor.init_parameters(cfg.seed, ids, STREAM_ACTOR_INIT, a.init_std)
            law = actor_start(cfg, plant, actor)
            if law is not None:
                with torch.no_grad():
                    W = getattr(actor, actor.law)
                    W.copy_(law.to(W))
    output_map = OutputMap(list(plant.input_limits), a.output, a.gradient)
    c0, delta = resolve_surface(cfg)  # a validated config's are filled already
    ctrl = SelfLearningController(critic, actor, output_map, c0, delta)
    return ctrl.to(device=cfg.device, dtype=dtype_of(cfg))


def actor_start(cfg: Config, plant: EulerLagrangePlant, actor: LearnerModule | None) -> torch.Tensor | None:
    """Where ``actor.start=bump`` starts an action model linear in ``z`` (``LearnerModule.law``): at
    the bump test's decoupling law (``control.surface.decoupling_law``), each row of ``Wa`` of the
    norm a random draw's row has on average (``init_std sqrt(n)``), every learner the same; None (the
    random draw) for ``actor.start=random``, an underactuated plant, or a model without a ``law``.

    The paper is silent on the initial weights. This one law is what one bump test of each actuator
    says about a fully actuated plant, so it is what a model-free learner can start from; on the
    suite's fully actuated plants it lifts the horizontal arm from 0.949 to 0.996 and the spring
    chain from 0.941 to 1.000 after 30 s (seed 0), and on the underactuated ones, where the law
    reduces to ``-G^T`` (m = 1), it lost (docs/suite.md)."""
    if cfg.actor.start != "bump" or actor is None or getattr(actor, actor.law or "", None) is None:
        return None
    W = decoupling_law(plant, resolve_surface(cfg, plant)[1])
    if W is None:
        return None
    return cfg.actor.init_std * W.shape[1] ** 0.5 * W


def start_words(cfg: Config) -> str:
    """Where ``cfg``'s action model starts, in words, for the run's first line."""
    if cfg.actor.model is None:
        return "no action model"
    plant = build_target("plant", cfg.plant)
    actor = build_target("actor.model", cfg.actor.model, plant, 1)
    if actor_start(cfg, plant, actor) is not None:
        return "action model from the bump test's decoupling law (actor.start)"
    return "action model from a random draw"


def scale_words(cfg: Config) -> str | None:
    """What Si and Wang's networks read (``x / scale``, not the surface) and where the scale came
    from, for the run's first line; None for models that read the surface."""
    plant = build_target("plant", cfg.plant)
    key, model = (
        ("actor.model", cfg.actor.model)
        if cfg.actor.model is not None
        else ("critic.model", cfg.critic.model)
    )
    divisor = getattr(build_target(key, model, plant, 1), "divisor", None)
    if divisor is None:
        return None
    if model.get("scale") is not None:
        why = "set in the config"
    elif plant.input_scale is not None:
        why = "the plant's input_scale"
    else:
        why = "from the plant's spec and a bump test (slvsc_torch/control/surface.py)"
    return "inputs: x / [" + ", ".join(f"{v:.4g}" for v in divisor.tolist()) + f"] ({why})"


def build_rule(cfg: Config, plant: EulerLagrangePlant, controller: SelfLearningController) -> LearningRule:
    """The learning rule of ``cfg.rule`` (a ``_target_`` entry, ``conf/rule/``) for ``controller``."""
    settings = rule_settings(cfg)
    given = {"controller": controller, "plant": plant, "settings": settings, "seed": cfg.seed,
             "dtype": dtype_of(cfg)}  # fmt: skip
    return build_target("rule", cfg.rule, given=given)


def build_trainer(
    cfg: Config, plant: EulerLagrangePlant, controller: SelfLearningController, compile: bool = False
) -> Trainer:
    return Trainer(build_rule(cfg, plant, controller), compile=compile, share=share_key(cfg))


def share_key(cfg: Config) -> str:
    """``compile_step``'s key for ``cfg``'s steps: runs whose graphs are the same share one trace."""
    import json

    return json.dumps(graph_key(cfg), sort_keys=True, default=str)


def run_evaluation(
    cfg: Config,
    plant: EulerLagrangePlant,
    controller: SelfLearningController,
    start: torch.Tensor | None = None,
    record: bool = False,
    compile: bool | None = None,
) -> EvalResult:
    """The evaluation protocol of ``cfg.eval`` on frozen controllers; ``compile=None`` decides by
    ``cfg.compile`` (``use_compile`` on the learner-episode steps)."""
    e = cfg.eval
    if compile is None:
        compile = use_compile(cfg, controller.n_learners * e.episodes * int(round(e.episode_s / plant.tau)))
    return evaluate(
        controller,
        plant,
        episodes=e.episodes,
        episode_s=e.episode_s,
        settle_s=e.settle_s,
        init_half_width=e.half_width,
        seed=cfg.seed,
        dtype=dtype_of(cfg),
        start=start,
        record=record,
        compile=compile,
        noise=noise_of(cfg),
        share=(share_key(cfg), type(controller).__name__),
    )


# --- checkpoints that describe their controller ------------------------------------------------
def _entry(module: LearnerModule) -> dict:
    cls = type(module)
    return {"_target_": f"{cls.__module__}.{cls.__qualname__}", **module.hparams}


def describe(controller: SelfLearningController) -> dict:
    """The controller as plain data: model classes and constructor arguments (as Stable-Baselines3
    saves a policy), the output map and the surface; with the weights, all ``load_controller`` needs."""
    om = controller.output_map
    return {
        "n_learners": controller.n_learners,
        "critic": _entry(controller.critic),
        "actor": None if controller.actor is None else _entry(controller.actor),
        "output_map": {"force_mag": list(om.limits), "output": om.output, "gradient": om.gradient},
        "c0": controller.c0,
        "delta": controller.delta.tolist(),
    }


def controller_from(description: dict, weights: dict, device: str = "cpu") -> SelfLearningController:
    """A controller rebuilt from ``describe``'s output and its ``state_dict``."""
    from hydra.utils import instantiate

    n = description["n_learners"]
    critic = instantiate(description["critic"], n)
    actor = None if description["actor"] is None else instantiate(description["actor"], n)
    ctrl = SelfLearningController(
        critic, actor, OutputMap(**description["output_map"]), description["c0"], description["delta"]
    )
    ctrl.load_state_dict(weights)
    return ctrl.to(device=device, dtype=weights["delta"].dtype)


def load_controller(path: str | Path, learner: int = 0, device: str = "cpu") -> FrozenController:
    """Learner ``learner``'s frozen controller from a checkpoint: a callable ``x (..., 2n) -> a (..., m)``.

    Needs only the checkpoint (its ``models`` entry describes the controller); loads with
    ``torch.load(weights_only=True)``.
    """
    data = load_checkpoint(path, require=("controller", "models"))
    desc = data["models"]
    if not 0 <= learner < desc["n_learners"]:
        raise ValueError(
            f"learner={learner!r} is not allowed; this checkpoint has learners 0..{desc['n_learners'] - 1}"
        )
    try:
        ctrl = controller_from(desc, data["controller"], device)
    except Exception as exc:
        reason = first_line(exc)
        raise CheckpointError(f"checkpoint={str(path)!r} cannot rebuild its controller: {reason}") from None
    return FrozenController(ctrl.select(learner))
