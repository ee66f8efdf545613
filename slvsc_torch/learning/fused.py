"""The learning step of ``Trainer.learn_step`` + ``ADHDP.update`` with closed-form gradients, fused.

The same numbers as the autograd path (Eq. 15-18 as implemented in ``adhdp.py``; per step, float64 to
round-off, float32 to ~1e-6 relative; restart states bit for bit), computed without autograd:

- linear critic ``J = Wc . phi``, ``phi = [psi, psi u/F]``: ``dE_c/dWc = e_c phi``, and
  ``J = A + (u/F) S`` with ``A = Wc_psi . psi``, ``S = Wc_u . psi = dJ/d(u/F)``;
- linear action model ``v = Wa . psi``: ``dE_a/dWa = J (dJ/du) (du/dv) psi``, with ``du/dv`` from the
  straight-through surrogate (``F (1 - tanh^2 v)`` or ``F``);
- the raw (paper-literal) models: the same with ``phi = [x, u/F, 1]`` and ``[x, 1]``;
- the MLP models: hand-written back-propagation through their one tanh layer.

The order of operations follows the autograd path (e.g. ``lr * (e_c * phi)``, the straight-through
value ``(hard + soft) - soft``, ``(g / F) * F`` through the output map); dot products are summed in
another order, which is where the round-off differences come from.

``fused_learn_step`` is a pure function of tensors (weights, states, counters -> new tensors) with no
``.item()`` and no Python branch on a tensor value, so ``torch.compile`` takes the whole step (plant,
both updates, divergence guard, restarts) as one graph (``fullgraph=True``, ``dynamic=False``), even
several steps per call. (The one exception, ``StepSpec.lazy_restart``, is for the eager step only:
it skips drawing restart states on a step where no learner failed, a fifth of the eager step at one
learner.) Its tensors are *blocked*: learner ``b * L + l`` sits at ``[b, ..., l]``, so
that every operation is elementwise across the ``L`` lanes (one SIMD register for ``L = 16``) and one
block's weights are contiguous.

``FusedTrainer`` wraps a ``Trainer`` and advances it with the fused step (same ``learn_step`` and
``state_dict``); ``check_supported`` raises ``FusedUnsupported`` with the reason for a configuration
the fused step does not cover (any option it does not know, unless at its default), so that a caller
can fall back to the autograd ``Trainer`` (``fast_trainer`` does that).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from collections.abc import Callable
from typing import Any, NamedTuple

import torch

from slvsc_torch import rng
from slvsc_torch.control.actor import LinearActor, MLPActor, RawLinearActor, SurfaceActor
from slvsc_torch.control.batched import BatchedMLP
from slvsc_torch.control.controller import SelfLearningController
from slvsc_torch.control.critic import LinearCritic, MLPCritic, RawLinearCritic
from slvsc_torch.control.features import RBFGrid
from slvsc_torch.control.omega import OutputMap
from slvsc_torch.learning.adhdp import ADHDP, ADHDPSettings
from slvsc_torch.learning.trainer import Trainer
from slvsc_torch.rng import STREAM_EXPLORE, STREAM_INIT

Tensors = tuple[torch.Tensor, ...]


class FusedUnsupported(NotImplementedError):
    """This configuration is not covered by the fused step; use the autograd ``Trainer`` instead."""


# --- what the fused step covers ----------------------------------------------------------------
_CRITICS = {LinearCritic: "linear", RawLinearCritic: "raw", MLPCritic: "mlp"}
_ACTORS = {LinearActor: "linear", SurfaceActor: "surface", RawLinearActor: "raw", MLPActor: "mlp"}
# Parameters (in the module's layout) and the hyper-parameters each model's math here depends on.
_PARAMS = {
    "linear": ("W",),
    "surface": ("W",),
    "raw": ("W",),
    "mlp": ("net.W1", "net.b1", "net.w2", "net.b2"),
}
_HPARAMS = {
    LinearCritic: {"dim", "centers", "span"},
    RawLinearCritic: {"state_dim"},
    MLPCritic: {"dim", "hidden"},
    LinearActor: {"dim", "centers", "span"},
    SurfaceActor: {"dim"},
    RawLinearActor: {"state_dim"},
    MLPActor: {"dim", "hidden"},
}
_SETTINGS = {
    "gamma",
    "lr_critic",
    "lr_actor",
    "critic_cycles",
    "actor_cycles",
    "bellman",
    "failure_cost",
    "actor_loss",  # "half_square" (Eq. 17) or "J"
    "actor_on_failure",
    "replay",  # must be 0 (no replay buffer)
    "replay_batch",  # only read when replay > 0
    "replay_seed",  # only read when replay > 0
    "critic_rule",  # must be "sgd" (Eq. 16)
}
_INIT_ARGS = {
    SelfLearningController: {"self", "critic", "actor", "output_map", "c0", "delta"},
    OutputMap: {"self", "force_mag", "output", "gradient"},
    RBFGrid: {"self", "dim", "centers", "span"},
    BatchedMLP: {"self", "n_learners", "in_dim", "hidden"},
    ADHDP: {"self", "controller", "settings"},
    Trainer: {
        "self",
        "plant",
        "controller",
        "adhdp",
        "seed",
        "init_half_width",
        "limits",
        "dtype",
        "explore",
    },
}
_ADHDP_ATTRS = {"controller", "settings", "diverged"}
_OUTPUT_ATTRS = {"force_mag", "output", "gradient"}


def _unsupported(what: str) -> FusedUnsupported:
    return FusedUnsupported(f"the fused learning step does not cover {what}; use the autograd Trainer")


def _check_new_init_args(obj: Any, known: set[str], what: str) -> None:
    """A constructor argument added after this module was written must sit at its default value.

    New options are expected to default to today's behaviour; any other value may change the math,
    which this module would then silently not follow.
    """
    for name, p in inspect.signature(type(obj).__init__).parameters.items():
        if name in known or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        hparams = getattr(obj, "hparams", {})
        value = hparams[name] if name in hparams else getattr(obj, name, p.default)
        if p.default is inspect.Parameter.empty or value != p.default:
            raise _unsupported(f"{what} option {name}={value!r}")


def _check_model(model: torch.nn.Module, table: dict, what: str) -> str:
    kind = table.get(type(model))
    if kind is None:
        raise _unsupported(f"{what} of type {type(model).__name__}")
    extra = set(model.hparams) - _HPARAMS[type(model)]
    for name in sorted(extra):
        default = inspect.signature(type(model).__init__).parameters.get(name)
        if default is None or default.default != model.hparams[name]:
            raise _unsupported(f"{what} option {name}={model.hparams[name]!r}")
    names = tuple(name for name, _ in model.named_parameters())
    if names != _PARAMS[kind]:
        raise _unsupported(f"{what} parameters {list(names)} (expected {list(_PARAMS[kind])})")
    buffers = {name for name, _ in model.named_buffers()}
    if buffers - {"features.grid"}:
        raise _unsupported(f"{what} buffers {sorted(buffers)}")
    if kind == "linear":
        if type(model.features) is not RBFGrid:
            raise _unsupported(f"{what} features of type {type(model.features).__name__}")
        _check_new_init_args(model.features, _INIT_ARGS[RBFGrid], f"{what} features")
    if kind == "mlp":
        if type(model.net) is not BatchedMLP:
            raise _unsupported(f"{what} network of type {type(model.net).__name__}")
        _check_new_init_args(model.net, _INIT_ARGS[BatchedMLP], f"{what} network")
    return kind


def check_supported(trainer: Trainer) -> None:
    """Raise ``FusedUnsupported`` (with the reason) unless the fused step computes this trainer's step."""
    if type(trainer) is not Trainer:
        raise _unsupported(f"a trainer of type {type(trainer).__name__}")
    _check_new_init_args(trainer, _INIT_ARGS[Trainer], "trainer")
    ctrl, adhdp = trainer.controller, trainer.adhdp
    if type(ctrl) is not SelfLearningController:
        raise _unsupported(f"a controller of type {type(ctrl).__name__}")
    _check_new_init_args(ctrl, _INIT_ARGS[SelfLearningController], "controller")
    if type(adhdp) is not ADHDP or adhdp.controller is not ctrl:
        raise _unsupported("a learning rule other than ADHDP on the trainer's own controller")
    _check_new_init_args(adhdp, _INIT_ARGS[ADHDP], "ADHDP")
    for name in sorted(set(vars(adhdp)) - _ADHDP_ATTRS):
        # the state of options that are off (a replay buffer, RLS matrices) is None or 0 until used
        value = getattr(adhdp, name)
        if not (value is None or (isinstance(value, int) and value == 0)):
            raise _unsupported(f"ADHDP state {name} (in use)")
    st = adhdp.settings
    if type(st) is not ADHDPSettings:
        raise _unsupported(f"settings of type {type(st).__name__}")
    for f in dataclasses.fields(st):
        if f.name in _SETTINGS:
            continue
        default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        if getattr(st, f.name) != default:
            raise _unsupported(f"ADHDP option {f.name}={getattr(st, f.name)!r}")
    if getattr(st, "replay", 0) != 0:
        raise _unsupported(f"replay={st.replay!r} (a replay buffer)")
    if getattr(st, "critic_rule", "sgd") != "sgd":
        raise _unsupported(f"critic_rule={st.critic_rule!r}")
    if getattr(st, "actor_loss", "half_square") not in ("half_square", "J"):
        raise _unsupported(f"actor_loss={st.actor_loss!r}")
    if st.bellman not in ("semi_gradient", "residual"):
        raise _unsupported(f"bellman={st.bellman!r}")
    if int(st.critic_cycles) != st.critic_cycles or st.critic_cycles < 1:
        raise _unsupported(f"critic_cycles={st.critic_cycles!r} (it must be an integer >= 1)")
    if int(st.actor_cycles) != st.actor_cycles or st.actor_cycles < 0:
        raise _unsupported(f"actor_cycles={st.actor_cycles!r} (it must be an integer >= 0)")
    om = ctrl.output_map
    if type(om) is not OutputMap or set(vars(om)) - _OUTPUT_ATTRS:
        raise _unsupported("an output map other than OutputMap(force_mag, output, gradient)")
    _check_new_init_args(om, _INIT_ARGS[OutputMap], "output map")
    if om.output not in ("bang_bang", "tanh") or om.gradient not in ("tanh", "identity"):
        raise _unsupported(f"output={om.output!r} with gradient={om.gradient!r}")
    _check_model(ctrl.critic, _CRITICS, "critic")
    if ctrl.actor is not None:
        _check_model(ctrl.actor, _ACTORS, "actor")
    dtypes = {p.dtype for p in ctrl.parameters()}
    if dtypes != {trainer.dtype}:
        raise _unsupported(f"weights of dtype {sorted(map(str, dtypes))} with states of {trainer.dtype}")
    if trainer.x.shape != (ctrl.n_learners, 2 * trainer.plant.n_coords):
        raise _unsupported(f"states of shape {tuple(trainer.x.shape)}")


# --- the static description of one step (Python constants baked into the graph) ----------------
@dataclasses.dataclass(frozen=True)
class _Model:
    kind: str  # "linear" | "raw" | "mlp" | "greedy"
    obs: str = "s"  # "s" (z = s / delta) or "x"
    span: float = 0.0  # RBF clamp ("linear")
    inv_two_sigma2: float = 0.0  # RBF width ("linear")


@dataclasses.dataclass(frozen=True)
class StepSpec:
    """Everything about a step that is not a tensor (read from a ``Trainer`` by ``spec_of``)."""

    plant: Any  # the plant; ``plant.step`` is a pure tensor function
    n_coords: int
    critic: _Model
    actor: _Model
    share_features: bool  # critic and actor use the same RBF grid: compute psi once
    force_mag: float
    output: str
    gradient: str
    c0: float
    gamma: float
    lr_critic: float
    lr_actor: float
    critic_cycles: int
    actor_cycles: int
    residual: bool
    failure_cost: float | None
    actor_loss: str = "half_square"  # E_a = J^2 / 2 (Eq. 17) or "J"
    explore: float = 0.0  # Trainer's probability of flipping the applied force during learning
    actor_on_failure: bool = True  # False: the action model keeps its weights on a failing step
    barriers: bool = False  # store per-learner coefficients (see _realized); for torch.compile
    lazy_restart: bool = False  # eager only: draw restart states only on a step where a learner failed


class FusedState(NamedTuple):
    """The learning state with the learner axis last: ``x (2n, N)``, weights ``(..., N)``."""

    x: torch.Tensor
    step_count: torch.Tensor  # 0-d int64
    failures: torch.Tensor  # (N,) int64
    diverged: torch.Tensor  # 1.0 where diverged, else 0.0 (a float mask vectorizes where a bool one does not)
    critic: Tensors
    actor: Tensors


class FusedConsts(NamedTuple):
    """Per-run constants of a step (tensors, so that they are graph inputs rather than baked in)."""

    learner_hash: torch.Tensor  # (N,) int64: the (seed, learner) part of the restart draws' hash
    limits: torch.Tensor  # (2n,)
    delta: torch.Tensor  # (n,)
    half_width: torch.Tensor  # (2n,)
    critic_grid: torch.Tensor  # RBF centers (empty if not "linear")
    actor_grid: torch.Tensor


def _model_spec(model, kind: str) -> _Model:
    if kind == "greedy":
        return _Model("greedy")
    if kind == "linear":
        f = model.features
        return _Model(kind, model.obs, f.span, f.inv_two_sigma2)
    return _Model(kind, model.obs)


def spec_of(trainer: Trainer) -> StepSpec:
    check_supported(trainer)
    ctrl, st = trainer.controller, trainer.adhdp.settings
    critic = _model_spec(ctrl.critic, _CRITICS[type(ctrl.critic)])
    actor = _model_spec(ctrl.actor, "greedy" if ctrl.actor is None else _ACTORS[type(ctrl.actor)])
    share = (
        critic.kind == actor.kind == "linear"
        and (critic.span, critic.inv_two_sigma2) == (actor.span, actor.inv_two_sigma2)
        and ctrl.critic.features.grid.shape == ctrl.actor.features.grid.shape
        and bool((ctrl.critic.features.grid == ctrl.actor.features.grid).all())
    )
    return StepSpec(
        plant=trainer.plant,
        n_coords=trainer.plant.n_coords,
        critic=critic,
        actor=actor,
        share_features=share,
        force_mag=ctrl.output_map.force_mag,
        output=ctrl.output_map.output,
        gradient=ctrl.output_map.gradient,
        c0=ctrl.c0,
        gamma=float(st.gamma),
        lr_critic=float(st.lr_critic),
        lr_actor=float(st.lr_actor),
        critic_cycles=int(st.critic_cycles),
        actor_cycles=int(st.actor_cycles),
        residual=st.bellman == "residual",
        failure_cost=None if st.failure_cost is None else float(st.failure_cost),
        actor_loss=getattr(st, "actor_loss", "half_square"),
        explore=float(getattr(trainer, "explore", 0.0)),
        actor_on_failure=bool(getattr(st, "actor_on_failure", True)),
    )


# --- layout: the modules' (N, ...) <-> blocked (B, ..., L), learner b * L + l ------------------------
def to_blocked(t: torch.Tensor, lanes: int) -> torch.Tensor:
    """``(N, *shape) -> (N // lanes, *shape, lanes)``."""
    b = t.view(t.shape[0] // lanes, lanes, *t.shape[1:])
    return b.permute(0, *range(2, b.dim()), 1).contiguous()


def from_blocked(t: torch.Tensor) -> torch.Tensor:
    """``(B, *shape, L) -> (B * L, *shape)``."""
    b = t.permute(0, t.dim() - 1, *range(1, t.dim() - 1))
    return b.reshape(b.shape[0] * b.shape[1], *b.shape[2:])


def _lanes(t: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    """View a per-learner ``(B, L)`` tensor so that it broadcasts against ``(B, ..., L)``."""
    return t.view(t.shape[0], *([1] * (like.dim() - 2)), t.shape[-1])


def learner_hash(seed: int, learner_ids: torch.Tensor) -> torch.Tensor:
    """The first two rounds of ``rng.hash_uint32`` (seed, learner); they do not change between steps."""
    seed_t = torch.as_tensor(seed & rng._MASK, dtype=torch.int64, device=learner_ids.device)
    h = rng._fmix32(seed_t ^ 0x9E3779B9)
    return rng._fmix32(h ^ (learner_ids.to(torch.int64) & rng._MASK))


def _uniform(learner_hash: torch.Tensor, counter: torch.Tensor, stream: int, dtype) -> torch.Tensor:
    """``rng.uniform(seed, learner, counter, stream, dtype)`` from the precomputed ``learner_hash``."""
    h = rng._fmix32(learner_hash ^ (counter & rng._MASK))
    h = rng._fmix32(h ^ (stream & rng._MASK))
    return (h >> 8).to(dtype) * (1.0 / (1 << 24))


def restart_states(
    learner_hash: torch.Tensor, counter: torch.Tensor, half_width: torch.Tensor, stream: int = STREAM_INIT
) -> torch.Tensor:
    """``trainer.random_states(seed, ids, counter, half_width, stream)``, bit for bit, blocked.

    The remaining two hash rounds of ``rng.hash_uint32`` and ``rng.uniform``'s scaling, on the
    precomputed ``learner_hash`` ``(B, L)``; ``counter`` is a 0-d int64 tensor (the same for every
    learner). Returns ``(B, 2n, L)``.
    """
    comp = torch.arange(half_width.numel(), device=learner_hash.device).view(1, -1, 1)
    u = _uniform(learner_hash.unsqueeze(1), counter * 64 + comp, stream, half_width.dtype)
    return (2.0 * u - 1.0) * half_width.view(1, -1, 1)


# --- the models, blocked: features on axis 1, per-learner values (B, L) -----------------------------
def _rbf(z: torch.Tensor, grid: torch.Tensor, m: _Model) -> torch.Tensor:
    """``RBFGrid.forward``, the same operations in the same order: ``(B, dim, L) -> (B, C, .., C, L)``.

    The features stay an outer product of ``dim`` axes (``RBFGrid`` flattens them, row-major), so
    that compiled loops index them without divisions.
    """
    z = z.clamp(-m.span, m.span)
    g = torch.exp(-((z.unsqueeze(2) - grid.view(1, 1, -1, 1)) ** 2) * m.inv_two_sigma2)
    out = g[:, 0]
    for d in range(1, z.shape[1]):
        out = out.unsqueeze(-2) * g[:, d].view(g.shape[0], *([1] * d), *g.shape[2:])
    return out


def _dot(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Per-learner dot product over the feature axes of ``(B, ..., L)`` tensors."""
    p = a * b
    return p.sum(tuple(range(1, p.dim() - 1)))


def _mlp_forward(p: Tensors, inp: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``BatchedMLP``: ``w2 . tanh(W1 inp + b1) + b2``; ``W1 (B, H, I, L)``, ``inp (B, I, L)``."""
    W1, b1, w2, b2 = p
    h = torch.tanh((W1 * inp.unsqueeze(1)).sum(2) + b1)
    return (h * w2).sum(1) + b2, h


def _mlp_backward(p: Tensors, inp: torch.Tensor, h: torch.Tensor, g: torch.Tensor, need_input: bool):
    """Gradients of ``g * out`` w.r.t. ``(W1, b1, w2, b2)`` (and the input if asked)."""
    W1, _, w2, _ = p
    g_pre = g.unsqueeze(1) * w2 * (1 - h * h)
    grads = (g_pre.unsqueeze(2) * inp.unsqueeze(1), g_pre, g.unsqueeze(1) * h, g)
    return grads, ((g_pre.unsqueeze(2) * W1).sum(1) if need_input else None)


class _Obs(NamedTuple):
    """What the models see at one state: raw ``x``, ``z = s / delta`` and the RBF features."""

    x: torch.Tensor
    z: torch.Tensor | None
    psi_c: torch.Tensor | None
    psi_a: torch.Tensor | None


def _observe(spec: StepSpec, consts: FusedConsts, x: torch.Tensor) -> _Obs:
    n = spec.n_coords
    z = None
    if "s" in (spec.critic.obs, spec.actor.obs):
        # SelfLearningController.observe: sliding_surface(x, c0) / delta
        z = (spec.c0 * x[:, :n] + x[:, n:]) / consts.delta.view(1, -1, 1)
    psi_c = _rbf(z, consts.critic_grid, spec.critic) if spec.critic.kind == "linear" else None
    psi_a = None
    if spec.actor.kind == "linear":
        psi_a = psi_c if spec.share_features else _rbf(z, consts.actor_grid, spec.actor)
    return _Obs(x, z, psi_c, psi_a)


def _critic_inputs(spec: StepSpec, o: _Obs, un: torch.Tensor) -> torch.Tensor:
    kind, un = spec.critic.kind, un.unsqueeze(1)
    if kind == "linear":  # action_product [psi, psi * u/F], as (B, 2, K, L): psi * (1, u/F)
        m = torch.cat((torch.ones_like(un), un), 1)
        return o.psi_c.unsqueeze(1) * m.view(*m.shape[:2], *([1] * (o.psi_c.dim() - 2)), m.shape[-1])
    if kind == "raw":  # [x, u/F, 1]
        return torch.cat((o.x, un, torch.ones_like(un)), 1)
    return torch.cat((o.z, un), 1)  # mlp: (z, u/F)


def _critic(spec: StepSpec, wc: Tensors, o: _Obs, un: torch.Tensor):
    """``J(x, u)`` and what its backward pass needs (the MLP and raw critics)."""
    inp = _critic_inputs(spec, o, un)
    if spec.critic.kind == "mlp":
        J, h = _mlp_forward(wc, inp)
        return J, (inp, h)
    return _dot(inp, wc[0]), (inp, None)


def _critic_at(spec: StepSpec, wc: Tensors, o: _Obs) -> Callable:
    """The critic at one state, as ``u/F -> (J, cache)``.

    The linear critic is ``J = A + (u/F) S`` with ``A = Wc_psi . psi`` and ``S = Wc_u . psi``: two
    dot products per state serve every action (greedy scoring, the actor's straight-through action)
    and give ``dJ/d(u/F) = S``. (The autograd path sums the 2K products of ``Wc . [psi, psi u/F]``
    in one go; the two agree to round-off.)
    """
    if spec.critic.kind != "linear":
        return lambda un: _critic(spec, wc, o, un)
    A, S = _dot(wc[0][:, 0], o.psi_c), _dot(wc[0][:, 1], o.psi_c)
    return lambda un: (A + un * S, (un, A, S))


def _critic_grads(spec: StepSpec, wc: Tensors, o: _Obs, cache, g: torch.Tensor) -> Tensors:
    """Gradient of ``g * J`` w.r.t. the critic weights (semi-gradient: features held fixed)."""
    if spec.critic.kind == "linear":
        phi = _critic_inputs(spec, o, cache[0])
        return (_lanes(g, phi) * phi,)
    inp, h = cache
    if spec.critic.kind == "mlp":
        return _mlp_backward(wc, inp, h, g, need_input=False)[0]
    return (_lanes(g, inp) * inp,)


def _critic_du(spec: StepSpec, wc: Tensors, o: _Obs, cache, g: torch.Tensor) -> torch.Tensor:
    """``g * dJ/d(u/F)``, the critic's action gradient of Eq. (18)."""
    kind = spec.critic.kind
    if kind == "linear":
        return g * cache[2]
    inp, h = cache
    if kind == "raw":
        return g * wc[0][:, o.x.shape[1]]
    return _mlp_backward(wc, inp, h, g, need_input=True)[1][:, spec.n_coords]


def _actor_inputs(spec: StepSpec, o: _Obs) -> torch.Tensor:
    kind = spec.actor.kind
    if kind == "linear":
        return o.psi_a
    if kind == "raw":  # [x, 1]
        return torch.cat((o.x, torch.ones_like(o.x[:, :1])), 1)
    return o.z  # surface (v = Wa . z) and mlp


def _actor(spec: StepSpec, wa: Tensors, o: _Obs):
    """The action model's pre-activation ``v`` and what its backward pass needs."""
    inp = _actor_inputs(spec, o)
    if spec.actor.kind == "mlp":
        v, h = _mlp_forward(wa, inp)
        return v, (inp, h)
    return _dot(inp, wa[0]), (inp, None)


def _actor_grads(spec: StepSpec, wa: Tensors, cache, g: torch.Tensor) -> Tensors:
    inp, h = cache
    if spec.actor.kind == "mlp":
        return _mlp_backward(wa, inp, h, g, need_input=False)[0]
    return (_lanes(g, inp) * inp,)


def _any(mask: torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
    """``mask.any(1)`` as 1.0 / 0.0 (a float max: bool reductions compile to slow int64 mask code)."""
    return mask.to(dtype).amax(1)


def _out_of_bounds(x: torch.Tensor, limits: torch.Tensor) -> torch.Tensor:
    """``trainer.out_of_bounds``: any ``|x_i| > limit_i`` or a non-finite ``x_i``; ``x (B, 2n, L)``."""
    a = x.abs()
    inside = (a <= limits.view(1, -1, 1)) & (a < math.inf)  # False for NaN, inf and beyond the limit
    return _any(~inside, x.dtype) > 0


def _hard(spec: StepSpec, v: torch.Tensor) -> torch.Tensor:
    """``OutputMap.hard``: the force applied."""
    F = spec.force_mag
    if spec.output == "tanh":
        return F * torch.tanh(v)
    return torch.where(v >= 0, F, -F).to(v.dtype)


def _greedy(spec: StepSpec, critic_at: Callable, like: torch.Tensor) -> torch.Tensor:
    """Eq. (14) over Omega = (-F, +F), with ``argmin``'s rule: the first minimum, NaN counting as one."""
    F = spec.force_mag
    one = torch.ones_like(like)
    J_minus = critic_at(one * (-F) / F)[0]
    J_plus = critic_at(one * F / F)[0]
    plus = (J_plus < J_minus) | (J_plus.isnan() & ~J_minus.isnan())
    return torch.where(plus, F, -F).to(like.dtype)


def _nonfinite(w: torch.Tensor, split: bool) -> torch.Tensor:
    """1.0 where a learner has a non-finite entry in ``w`` (B, ..., L), else 0.0.

    A float max: inductor folds ``w * 0`` to 0, and bool reductions compile to slow int64 mask code.
    With ``split``, one max per index of the first feature axis (the linear critic's two halves, so
    that the pass can share its loops with the halves' dot products).
    """
    if split:
        return torch.stack([_nonfinite(part, False) for part in w.unbind(1)]).amax(0)
    bad = (~(w.abs() < math.inf)).to(w.dtype)
    return bad.amax(tuple(range(1, w.dim() - 1))) if w.dim() > 2 else bad


def _guard(old: Tensors, new: Tensors, diverged: torch.Tensor, split: bool) -> tuple[Tensors, torch.Tensor]:
    """ADHDP's divergence containment: a learner with a non-finite new weight keeps its old ones.

    ``ADHDP._sgd`` also multiplies the step by ``~diverged``; that cannot change the result (a learner
    already diverged keeps its old weights either way), so it is left out.
    """
    diverged = torch.maximum(diverged, torch.stack([_nonfinite(w, split) for w in new]).amax(0))
    mask = diverged > 0
    kept = tuple(torch.where(_lanes(mask, p), p, w) for p, w in zip(old, new, strict=True))
    return kept, diverged


def _sgd(old: Tensors, grads: Tensors, lr: float, diverged: torch.Tensor, split: bool = False):
    """``W - lr dE/dW`` under the divergence guard; returns the kept weights, ``diverged`` and the
    unguarded new weights."""
    new = tuple(p - lr * g for p, g in zip(old, grads, strict=True))
    return (*_guard(old, new, diverged, split), new)


def _realized(spec: StepSpec, t: torch.Tensor) -> torch.Tensor:
    """``t`` itself; compiled, a barrier that makes inductor store ``t`` instead of recomputing it.

    Inductor inlines a per-learner expression into every loop that reads it, so a coefficient used
    in a loop over the weights would be recomputed once per weight. A max over a broadcast of ``t``
    (exactly ``t``, NaN included) is a reduction, which inductor always stores.
    """
    if not spec.barriers:
        return t
    return t.unsqueeze(1).expand(t.shape[0], 2, *t.shape[1:]).amax(1)


# --- the step ------------------------------------------------------------------------------------
def fused_learn_step(
    spec: StepSpec, state: FusedState, consts: FusedConsts, record: bool = False, learn: bool = True
) -> tuple[FusedState, dict[str, torch.Tensor] | None]:
    """One ``Trainer.learn_step`` (with ``ADHDP.update``) for every learner, as a pure function.

    Tensors are blocked, ``(B, ..., L)`` for learner ``b * L + l``. Returns the new state and, with
    ``record``, the step's record (blocked too: ``x (B, 2n, L)``, ``s (B, n, L)``, the rest ``(B, L)``).
    """
    F = spec.force_mag
    x, wc, wa, diverged = state.x, state.critic, state.actor, state.diverged
    greedy = spec.actor.kind == "greedy"
    o = _observe(spec, consts, x)
    critic_x = _critic_at(spec, wc, o)
    # act
    if greedy:
        u = _realized(spec, _greedy(spec, critic_x, x[:, 0]))
        v = a_cache = None
    else:
        v, a_cache = _actor(spec, wa, o)
        u = _hard(spec, v)
    if spec.explore > 0.0:  # Trainer's exploratory flips: the other element of Omega, -u
        draw = _uniform(consts.learner_hash, state.step_count, STREAM_EXPLORE, x.dtype)
        u = _realized(spec, torch.where(draw < spec.explore, -u, u))
    # plant, failure, utility (Trainer.learn_step); the plant takes states on the last axis
    x_next = _realized(spec, spec.plant.step(x.transpose(1, 2), u.unsqueeze(-1)).transpose(1, 2))
    failed = _out_of_bounds(x_next, consts.limits)
    x_next = torch.where(_any(~(x_next.abs() < math.inf), x.dtype).unsqueeze(1) > 0, x, x_next)
    n = spec.n_coords
    s_next = spec.c0 * x_next[:, :n] + x_next[:, n:]
    U_next = _any(~(s_next.abs() < consts.delta.view(1, -1, 1)), x.dtype)  # utility(), Eq. (5)
    U_next = torch.where(failed, torch.ones_like(U_next), U_next)
    e_a = torch.zeros_like(U_next)
    if not learn:
        J, e_c = critic_x(u / F)[0], torch.zeros_like(U_next)
    else:
        # critic, Eq. (15)-(16)
        o_next = _observe(spec, consts, x_next)
        u_next = None if greedy else _hard(spec, _actor(spec, wa, o_next)[0])
        for cycle in range(spec.critic_cycles):
            if cycle > 0:
                critic_x = _critic_at(spec, wc, o)
            critic_next = _critic_at(spec, wc, o_next)
            if greedy:
                u_next = _realized(spec, _greedy(spec, critic_next, x[:, 0]))
            J_next, cache_next = critic_next(u_next / F)
            target = U_next + spec.gamma * J_next
            if spec.failure_cost is not None:
                target = torch.where(failed, torch.full_like(target, spec.failure_cost), target)
            J, cache = critic_x(u / F)
            e_c = _realized(spec, J - target)
            grads = _critic_grads(spec, wc, o, cache, e_c)
            if spec.residual:
                g_target = -e_c
                if spec.failure_cost is not None:
                    g_target = torch.where(failed, torch.zeros_like(g_target), g_target)
                grads_next = _critic_grads(spec, wc, o_next, cache_next, g_target * spec.gamma)
                grads = tuple(a + b for a, b in zip(grads, grads_next, strict=True))
            split = spec.critic.kind == "linear"
            wc, diverged, wc_new = _sgd(wc, grads, spec.lr_critic, diverged, split)
        if spec.critic.kind == "linear":
            # the kept weights' A and S, without reading them again: where the update was kept,
            # those of the new weights (summed in the same pass as the divergence check), else the
            # old ones (A and S above)
            _, A, S = cache
            mask = diverged > 0
            A_new, S_new = _dot(wc_new[0][:, 0], o.psi_c), _dot(wc_new[0][:, 1], o.psi_c)
            A, S = torch.where(mask, A, A_new), torch.where(mask, S, S_new)
            critic_x = lambda un: (A + un * S, (un, A, S))  # noqa: E731
        else:
            critic_x = _critic_at(spec, wc, o)
        # action model, Eq. (17)-(18), straight through the output map
        if not greedy:
            for cycle in range(spec.actor_cycles):
                if cycle > 0:
                    v, a_cache = _actor(spec, wa, o)
                t = torch.tanh(v)
                soft = F * (t if spec.gradient == "tanh" else v)
                # OutputMap.__call__: hard(v).detach() + soft - soft.detach() (or F tanh v)
                u_st = F * t if spec.output == "tanh" else _hard(spec, v) + soft - soft
                J_a, cache_a = critic_x(_realized(spec, u_st / F))
                e_a = J_a
                g_J = torch.ones_like(J_a) if spec.actor_loss == "J" else J_a  # dE_a/dJ
                g_u = _critic_du(spec, wc, o, cache_a, g_J) / F
                g_v = g_u * F * (1 - t * t) if "tanh" in (spec.output, spec.gradient) else g_u * F
                if not spec.actor_on_failure:  # ADHDP's hold: a zero step leaves the weights exactly
                    g_v = torch.where(failed, torch.zeros_like(g_v), g_v)
                g_v = _realized(spec, g_v)
                wa, diverged, _ = _sgd(wa, _actor_grads(spec, wa, a_cache, g_v), spec.lr_actor, diverged)
    step_count = state.step_count + 1
    if spec.lazy_restart and not bool(failed.any()):  # a Python branch on a tensor: eager only
        x_new = x_next.contiguous()
    else:
        restart = restart_states(consts.learner_hash, step_count, consts.half_width)
        x_new = torch.where(failed.unsqueeze(1), restart, x_next).contiguous()
    new = FusedState(
        x=x_new,
        step_count=step_count,
        failures=state.failures + failed.long(),
        diverged=diverged,
        critic=wc,
        actor=wa,
    )
    if not record:
        return new, None
    stats = {"x": x_next, "s": s_next, "U": U_next, "u": u, "failed": failed, "J": J}
    stats.update(e_c=e_c, e_a=e_a)
    return new, stats


def _flat(state: FusedState) -> Tensors:
    return (state.x, state.step_count, state.failures, state.diverged, *state.critic, *state.actor)


def fused_learn_steps(
    spec: StepSpec, state: FusedState, consts: FusedConsts, steps: int, learn: bool = True
) -> FusedState:
    """``steps`` fused steps in a row (unrolled when compiled); each is exactly one ``learn_step``."""
    for _ in range(steps):
        state = fused_learn_step(spec, state, consts, learn=learn)[0]
    return state


# Inductor settings for the fused step: keep the 2-element barriers of _realized as reductions, and
# recompute (rather than store) pointwise weight-sized expressions read by several loops.
COMPILE_OPTIONS = {"unroll_reductions_threshold": 1, "realize_reads_threshold": 16}


# --- a Trainer driven by the fused step ------------------------------------------------------------
class FusedTrainer:
    """Advances a ``Trainer`` with the fused step: same numbers, same ``state_dict``, much faster.

    Args:
        trainer: the autograd ``Trainer`` to drive (``check_supported`` must accept it).
        compile: ``torch.compile`` the step (``dynamic=False``, ``fullgraph=True``); compiled lazily
            on the first call, once per batch of ``unroll`` steps and per ``record`` flag.
        unroll: steps per compiled call in ``learn(n)`` (amortizes the per-call overhead at small N).
        lanes: learners per block of the internal layout ``(N / lanes, ..., lanes)``. By default,
            compiled: 16 where it divides N (one AVX-512 register of float32; a block's weights are
            then contiguous), else 1; eager: N. The numbers do not depend on it.
        compile_kwargs: extra ``torch.compile`` arguments (e.g. ``mode=...``, ``options=...``).

    The state lives here between calls; the wrapped trainer (its controller's weights, ``x``,
    counters) is brought up to date by ``sync()``, which ``state_dict()`` and the ``controller``
    property call. After changing the trainer directly, call ``pull()``.
    """

    def __init__(
        self,
        trainer: Trainer,
        compile: bool = False,
        unroll: int = 1,
        lanes: int | None = None,
        compile_kwargs: dict | None = None,
    ) -> None:
        if int(unroll) != unroll or unroll < 1:
            raise ValueError(f"unroll={unroll!r} is not allowed; it must be an integer >= 1")
        n = trainer.controller.n_learners
        if lanes is None:  # eager: one block (fewest, largest ops); compiled: 16 (see the docstring)
            lanes = n if not compile else 16 if n % 16 == 0 else 1
        if int(lanes) != lanes or lanes < 1 or n % lanes:
            raise ValueError(f"lanes={lanes!r} is not allowed; it must divide the number of learners ({n})")
        self.trainer = trainer
        self.spec = dataclasses.replace(spec_of(trainer), barriers=bool(compile), lazy_restart=not compile)
        self.compile, self.unroll, self.lanes = bool(compile), int(unroll), int(lanes)
        kwargs = dict(compile_kwargs or {})
        options = {**COMPILE_OPTIONS, **kwargs.pop("options", {})}
        self.compile_kwargs = {"dynamic": False, "fullgraph": True, "options": options, **kwargs}
        self._fns: dict[tuple, Callable] = {}
        ctrl, dtype, device = trainer.controller, trainer.dtype, trainer.device

        def grid(model):
            feats = getattr(model, "features", None)
            return torch.empty(0, dtype=dtype, device=device) if feats is None else feats.grid.to(dtype)

        self.consts = FusedConsts(
            learner_hash=self._blocked(learner_hash(trainer.seed, trainer.learner_ids)),
            limits=trainer.limits,
            delta=ctrl.delta.to(dtype),
            half_width=torch.as_tensor(trainer.init_half_width, dtype=dtype, device=device),
            critic_grid=grid(ctrl.critic),
            actor_grid=grid(ctrl.actor),
        )
        self.pull()

    def _blocked(self, t: torch.Tensor) -> torch.Tensor:
        return to_blocked(t.detach(), self.lanes)

    def _view(self, model, p: torch.Tensor, kind: str) -> torch.Tensor:
        # linear models: the weights of the RBF grid as (N, [2,] C, .., C): psi and psi u/F, unflattened
        if kind != "linear":
            return p
        f = model.features
        return p.view(
            p.shape[0], *((2,) if model is self.trainer.controller.critic else ()), *[f.centers] * f.dim
        )

    # state transfer
    def pull(self) -> None:
        """Take the wrapped trainer's state (weights, ``x``, counters) as the current state."""
        tr, ctrl = self.trainer, self.trainer.controller
        a, c = self.spec.actor.kind, self.spec.critic.kind
        actor = (
            ()
            if ctrl.actor is None
            else tuple(self._blocked(self._view(ctrl.actor, p, a)) for p in ctrl.actor.parameters())
        )
        self.step_count = int(tr.step_count)
        self.state = FusedState(
            x=self._blocked(tr.x),
            step_count=torch.tensor(self.step_count, dtype=torch.int64, device=tr.device),
            failures=self._blocked(tr.failures),
            diverged=self._blocked(tr.adhdp.diverged).to(tr.dtype),
            critic=tuple(self._blocked(self._view(ctrl.critic, p, c)) for p in ctrl.critic.parameters()),
            actor=actor,
        )

    def sync(self) -> Trainer:
        """Write the current state into the wrapped trainer (and its controller) and return it."""
        tr, ctrl, s = self.trainer, self.trainer.controller, self.state
        with torch.no_grad():
            for p, w in zip(ctrl.critic.parameters(), s.critic, strict=True):
                p.copy_(from_blocked(w).view(p.shape))
            if ctrl.actor is not None:
                for p, w in zip(ctrl.actor.parameters(), s.actor, strict=True):
                    p.copy_(from_blocked(w).view(p.shape))
        tr.x = from_blocked(s.x)
        tr.step_count = self.step_count
        tr.failures = from_blocked(s.failures)
        tr.adhdp.diverged = from_blocked(s.diverged) > 0
        return tr

    @property
    def controller(self) -> SelfLearningController:
        return self.sync().controller

    @property
    def x(self) -> torch.Tensor:
        """The current plant states ``(N, 2n)`` (a copy; the wrapped trainer's is stale until ``sync``)."""
        return from_blocked(self.state.x)

    @property
    def failures(self) -> torch.Tensor:
        """Failures so far per learner ``(N,)`` (a copy, like ``x``)."""
        return from_blocked(self.state.failures)

    def state_dict(self) -> dict:
        return self.sync().state_dict()

    def load_state_dict(self, state: dict) -> None:
        self.trainer.load_state_dict(state)
        self.pull()

    # stepping
    def _fn(self, steps: int, record: bool, learn: bool) -> Callable:
        """The step as ``fn(state, consts) -> stats``; it writes the new state into ``state``.

        In place, so that the weights are not copied each step (at 4096 learners they no longer fit
        the CPU's L2 cache twice); ``fused_learn_step`` itself stays a pure function.
        """
        key = (steps, record, learn)
        if key not in self._fns:
            spec = self.spec

            def fn(state: FusedState, consts: FusedConsts):
                new, stats = state, None
                for _ in range(steps):
                    new, stats = fused_learn_step(spec, new, consts, record=record, learn=learn)
                for old_t, new_t in zip(_flat(state), _flat(new), strict=True):
                    old_t.copy_(new_t)
                return stats

            self._fns[key] = torch.compile(fn, **self.compile_kwargs) if self.compile else fn
        return self._fns[key]

    # inference_mode rather than no_grad: no version counters or autograd metadata on the step's
    # temporaries: at one learner the eager step takes 0.70 ms instead of 1.01 (medians side by side);
    # the state tensors themselves are ordinary tensors, updated in place.
    @torch.inference_mode()
    def learn_step(self, record: bool = False, learn: bool = True) -> dict[str, torch.Tensor] | None:
        """``Trainer.learn_step`` (same semantics, and the same record with ``record=True``)."""
        stats = self._fn(1, record, learn)(self.state, self.consts)
        self.step_count += 1
        if stats is None:
            return None
        return {k: from_blocked(v) for k, v in stats.items()}

    @torch.inference_mode()
    def learn(self, steps: int, learn: bool = True) -> None:
        """``steps`` calls of ``learn_step()``, ``unroll`` steps per (compiled) call."""
        k = self.unroll
        for _ in range(steps // k):
            self._fn(k, False, learn)(self.state, self.consts)
        for _ in range(steps % k):
            self._fn(1, False, learn)(self.state, self.consts)
        self.step_count += steps


def fast_trainer(trainer: Trainer, **kwargs) -> FusedTrainer | Trainer:
    """A ``FusedTrainer`` where the fused step covers the configuration, else the trainer itself."""
    try:
        return FusedTrainer(trainer, **kwargs)
    except FusedUnsupported:
        return trainer


__all__ = [
    "FusedConsts",
    "FusedState",
    "FusedTrainer",
    "FusedUnsupported",
    "StepSpec",
    "check_supported",
    "fast_trainer",
    "fused_learn_step",
    "fused_learn_steps",
    "restart_states",
    "spec_of",
]
