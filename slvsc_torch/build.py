"""From a validated ``Config`` to plant, controller, learning rule and trainer."""

from __future__ import annotations

import inspect
from pathlib import Path

import torch

from slvsc_torch.config import Config, validate
from slvsc_torch.control import ACTORS, CRITICS, OutputMap, SelfLearningController
from slvsc_torch.control.batched import LearnerModule
from slvsc_torch.control.controller import FrozenController
from slvsc_torch.evaluation.protocol import EvalResult, evaluate
from slvsc_torch.io.checkpoint import CheckpointError, load_checkpoint
from slvsc_torch.learning.adhdp import ADHDP, ADHDPSettings, limits_tensor
from slvsc_torch.learning.trainer import Trainer
from slvsc_torch.plants import PLANTS
from slvsc_torch.plants.base import EulerLagrangePlant
from slvsc_torch.rng import STREAM_ACTOR_INIT, STREAM_CRITIC_INIT


def dtype_of(cfg: Config) -> torch.dtype:
    return getattr(torch, cfg.dtype)


def build_plant(cfg: Config) -> EulerLagrangePlant:
    p = cfg.plant
    kwargs = {k: v for k, v in vars(p).items() if k != "name"}
    return PLANTS[p.name](**kwargs)


def build_model(cls: type[LearnerModule], n_learners: int, **available) -> LearnerModule:
    """``cls(n_learners, ...)`` with the constructor arguments it names, taken from ``available``.

    ``available`` holds the plant's sizes (``dim`` = n, ``state_dim`` = 2n, ``n_inputs`` = m) and the
    config group's fields (``centers``, ``span``, ``hidden``); a constructor takes what it needs.
    """
    names = list(inspect.signature(cls).parameters)[1:]
    return cls(n_learners, **{k: available[k] for k in names if k in available})


def build_controller(cfg: Config, n_learners: int | None = None, init: bool = True) -> SelfLearningController:
    """Critic and action model for ``n_learners`` (default ``cfg.learners``), weights drawn per learner."""
    n = cfg.learners if n_learners is None else n_learners
    n_coords = PLANTS[cfg.plant.name].n_coords
    sizes = {"dim": n_coords, "state_dim": 2 * n_coords, "n_inputs": 1}
    c, a = cfg.critic, cfg.actor
    critic = build_model(CRITICS[c.name], n, **sizes, centers=c.centers, span=c.span, hidden=c.hidden)
    actor = None
    if a.name != "greedy":
        actor = build_model(ACTORS[a.name], n, **sizes, centers=a.centers, span=a.span, hidden=a.hidden)
    ids = torch.arange(n)
    if init:
        critic.init_parameters(cfg.seed, ids, STREAM_CRITIC_INIT, c.init_std)
        if actor is not None:
            actor.init_parameters(cfg.seed, ids, STREAM_ACTOR_INIT, a.init_std)
    output_map = OutputMap(cfg.plant.force_mag, a.output, a.gradient)
    ctrl = SelfLearningController(critic, actor, output_map, cfg.surface.c0, cfg.surface.delta)
    return ctrl.to(device=cfg.device, dtype=dtype_of(cfg))


def limits_of(cfg: Config) -> list[float]:
    return limits_tensor(cfg.failure.limits)


def settings_of(cfg: Config) -> ADHDPSettings:
    """The learning rule's settings from the config."""
    return ADHDPSettings(
        gamma=cfg.gamma,
        lr_critic=cfg.lr_critic,
        lr_actor=cfg.lr_actor,
        critic_cycles=cfg.critic.cycles,
        actor_cycles=cfg.actor.cycles,
        bellman=cfg.critic.bellman,
        failure_cost=cfg.failure.cost,
        replay=cfg.critic.replay,
        replay_batch=cfg.critic.replay_batch,
        actor_loss=cfg.actor.loss,
        critic_rule=cfg.critic.rule,
        rls_p0=cfg.critic.rls_p0,
        rls_forget=cfg.critic.rls_forget,
        actor_on_failure=cfg.actor.update_on_failure,
        explore=cfg.actor.explore,
    )


def build_trainer(
    cfg: Config, plant: EulerLagrangePlant, controller: SelfLearningController, compile: bool = False
) -> Trainer:
    rule = ADHDP(
        controller,
        plant,
        settings_of(cfg),
        seed=cfg.seed,
        init_half_width=cfg.init.half_width,
        limits=limits_of(cfg),
        dtype=dtype_of(cfg),
    )
    return Trainer(rule, compile=compile)


def run_evaluation(
    cfg: Config,
    plant: EulerLagrangePlant,
    controller: SelfLearningController,
    start: torch.Tensor | None = None,
    record: bool = False,
    compile: bool = False,
) -> EvalResult:
    """The evaluation protocol of ``cfg.eval`` on frozen controllers."""
    e = cfg.eval
    return evaluate(
        controller,
        plant,
        episodes=e.episodes,
        episode_s=e.episode_s,
        settle_s=e.settle_s,
        theta_band=e.theta_band,
        init_half_width=cfg.init.half_width if e.half_width is None else e.half_width,
        limits=limits_of(cfg),
        seed=cfg.seed,
        dtype=dtype_of(cfg),
        start=start,
        record=record,
    )


def load_controller(path: str | Path, learner: int = 0, device: str = "cpu") -> FrozenController:
    """Learner ``learner``'s frozen controller from a checkpoint: a callable ``x (..., 2n) -> a (..., m)``."""
    data = load_checkpoint(path)
    cfg = validate(data["config"])
    if not 0 <= learner < cfg.learners:
        raise ValueError(
            f"learner={learner!r} is not allowed; this checkpoint has learners 0..{cfg.learners - 1}"
        )
    cfg.device = device
    ctrl = build_controller(cfg, init=False)
    try:
        ctrl.load_state_dict(data["controller"])
    except (RuntimeError, KeyError) as exc:
        raise CheckpointError(f"checkpoint={str(path)!r} does not match its own config: {exc}") from None
    return FrozenController(ctrl.select(learner))
