"""The fused learning step computes what Trainer.learn_step + ADHDP.update compute with autograd."""

from __future__ import annotations

import dataclasses
import math

import pytest
import torch

from slvsc_torch.control import OutputMap, SelfLearningController, build_actor, build_critic
from slvsc_torch.learning.adhdp import ADHDP, ADHDPSettings
from slvsc_torch.learning.fused import (
    FusedTrainer,
    FusedUnsupported,
    check_supported,
    fast_trainer,
    learner_hash,
    restart_states,
    to_blocked,
)
from slvsc_torch.learning.trainer import Trainer
from slvsc_torch.plants import CartPole
from slvsc_torch.rng import STREAM_INIT, random_states

LIMITS = [math.radians(12), 2.4, math.inf, math.inf]
F64 = torch.float64


def trainer(critic="linear", actor="linear", n=7, dtype=F64, output="bang_bang", gradient="tanh",
            explore=0.0, seed=0, **settings) -> Trainer:  # fmt: skip
    c = build_critic(critic, n, 2, centers=7, span=3.0, hidden=6)
    a = build_actor(actor, n, 2, centers=7, span=3.0, hidden=6)
    ids = torch.arange(n)
    c.init_parameters(seed, ids, 100, 0.1)
    if a is not None:
        a.init_parameters(seed, ids, 200, 0.1)
    ctrl = SelfLearningController(c, a, OutputMap(10.0, output, gradient), 10.0, [2.0, 24.0]).to(dtype)
    rule = ADHDP(ctrl, ADHDPSettings(**settings))
    return Trainer(CartPole(), ctrl, rule, seed, [0.1, 0.0, 0.0, 0.0], LIMITS, dtype=dtype, explore=explore)


def assert_same_state(ref: Trainer, fused: FusedTrainer, rtol: float, atol: float) -> None:
    a, b = ref.state_dict(), fused.state_dict()
    assert a["step_count"] == b["step_count"]
    assert torch.equal(a["failures"], b["failures"])
    assert torch.equal(a["adhdp"]["diverged"], b["adhdp"]["diverged"])
    torch.testing.assert_close(b["x"], a["x"], rtol=rtol, atol=atol)
    for name, w in a["controller"].items():
        torch.testing.assert_close(b["controller"][name], w, rtol=rtol, atol=atol, msg=name)


def run_side_by_side(kwargs: dict, steps: int = 50, rtol=1e-9, atol=1e-11, **fused_kwargs) -> Trainer:
    """Both trainers from identical weights and states; every step's record and the end state agree."""
    ref, fused = trainer(**kwargs), FusedTrainer(trainer(**kwargs), **fused_kwargs)
    for step in range(steps):
        r, f = ref.learn_step(record=True), fused.learn_step(record=True)
        assert r.keys() == f.keys()
        for key in r:
            assert f[key].dtype == r[key].dtype, key
            if r[key].dtype == torch.bool:
                assert torch.equal(f[key], r[key]), (step, key)
            else:
                torch.testing.assert_close(f[key], r[key], rtol=rtol, atol=atol, msg=f"step {step}: {key}")
    assert_same_state(ref, fused, rtol, atol)
    return ref


MODELS = [(c, a) for c in ("linear", "raw", "mlp") for a in ("linear", "surface", "raw", "mlp", "greedy")]


@pytest.mark.parametrize(("critic", "actor"), MODELS)
def test_fused_step_equals_the_autograd_step_for_every_critic_and_action_model(critic, actor):
    ref = run_side_by_side({"critic": critic, "actor": actor})
    assert ref.failures.sum() > 0  # restarts were exercised


@pytest.mark.parametrize(
    "options",
    [
        {"gradient": "identity"},
        {"output": "tanh"},
        {"failure_cost": None},
        {"failure_cost": 10.0, "gamma": 0.9, "lr_critic": 0.01, "lr_actor": 0.1},
        {"critic_cycles": 3, "actor_cycles": 2},
        {"actor_cycles": 0},
        {"bellman": "residual"},
        {"bellman": "residual", "critic": "mlp", "actor": "mlp", "critic_cycles": 2},
        {"actor_loss": "J"},
        {"explore": 0.2},
        {"explore": 0.2, "actor": "greedy"},
        {"actor_on_failure": False},
        {"actor_on_failure": False, "actor": "surface", "critic_cycles": 2, "actor_cycles": 2},
    ],
    ids=lambda o: ",".join(f"{k}={v}" for k, v in o.items()),
)
def test_fused_step_equals_the_autograd_step_for_every_option(options):
    run_side_by_side(options)


@pytest.mark.parametrize("lanes", [1, 4, 28])
def test_the_blocked_layout_does_not_change_the_numbers(lanes):
    run_side_by_side({"n": 28}, steps=20, lanes=lanes)


def test_float32_agrees_to_about_1e_6_relative_per_step():
    ref, fused = trainer(dtype=torch.float32, n=64), FusedTrainer(trainer(dtype=torch.float32, n=64))
    for _ in range(20):
        fused.load_state_dict(ref.state_dict())  # each step from the same state
        r, f = ref.learn_step(record=True), fused.learn_step(record=True)
        for key in ("J", "e_c", "e_a", "x"):
            torch.testing.assert_close(f[key], r[key], rtol=2e-6, atol=2e-6)
        assert_same_state(ref, fused, rtol=2e-6, atol=2e-7)


def test_restart_states_are_the_trainers_draws_bit_for_bit():
    ids = torch.arange(300)
    for dtype in (torch.float32, F64):
        for counter in (0, 1, 17, 10**6):
            want = random_states(
                5, ids, torch.full_like(ids, counter), [0.1, 0.2, 0.0, 3.0], STREAM_INIT, dtype
            )
            hw = torch.tensor([0.1, 0.2, 0.0, 3.0], dtype=dtype)
            got = restart_states(to_blocked(learner_hash(5, ids), 4), torch.tensor(counter), hw)
            assert torch.equal(got.permute(0, 2, 1).reshape(300, 4), want)


def test_states_after_a_restart_are_bit_for_bit_those_of_the_autograd_trainer():
    ref, fused = trainer(), FusedTrainer(trainer())
    restarted = 0
    for _ in range(60):
        failed = ref.learn_step(record=True)["failed"]
        fused.learn_step()
        x_fused = fused.state_dict()["x"]
        assert torch.equal(x_fused[failed], ref.x[failed])
        restarted += int(failed.sum())
    assert restarted > 0


def test_learn_false_runs_the_step_without_updates():
    ref, fused = trainer(), FusedTrainer(trainer())
    for _ in range(10):
        r, f = ref.learn_step(record=True, learn=False), fused.learn_step(record=True, learn=False)
        torch.testing.assert_close(f["J"], r["J"], rtol=1e-12, atol=1e-12)
    assert_same_state(ref, fused, rtol=0, atol=0)


def test_a_learner_whose_new_weights_are_not_finite_keeps_its_weights_and_is_marked_diverged():
    ref, fused = trainer(), FusedTrainer(trainer())
    for t in (ref, fused.trainer):  # learner 2's critic sees an infinite weight: its update is not finite
        with torch.no_grad():
            t.controller.critic.W[2, 0] = math.inf
    fused.pull()
    before = fused.state_dict()["controller"]
    before = {k: v.clone() for k, v in before.items()}
    for _ in range(5):
        ref.learn_step()
        fused.learn_step()
    state = fused.state_dict()
    assert state["adhdp"]["diverged"].tolist() == [False, False, True, False, False, False, False]
    weights = [name for name in state["controller"] if name.startswith(("critic.", "actor."))]
    for name in weights:
        assert torch.equal(state["controller"][name][2], before[name][2]), name  # learner 2 is frozen
    others = [0, 1, 3, 4, 5, 6]  # and the others are not disturbed
    for name in weights:
        want = ref.state_dict()["controller"][name][others]
        torch.testing.assert_close(state["controller"][name][others], want, rtol=1e-9, atol=1e-11)


@pytest.mark.parametrize(("critic", "actor"), [("raw", "raw"), ("raw", "linear"), ("mlp", "mlp")])
def test_learners_whose_updates_overflow_diverge_as_in_the_autograd_trainer(critic, actor):
    # a huge step size overflows every learner's critic within a few steps (the RBF critic is left
    # out: its J = A - S for u = -F cancels to round-off, and round-off then decides everything)
    ref = run_side_by_side(
        {"critic": critic, "actor": actor, "lr_critic": 1e200}, steps=30, rtol=1e-6, atol=0
    )
    assert ref.adhdp.diverged.all()


def test_learn_n_steps_equals_n_learn_steps_and_state_dict_round_trips():
    ref, fused = trainer(), FusedTrainer(trainer())
    for _ in range(25):
        ref.learn_step()
    fused.learn(25)
    assert_same_state(ref, fused, rtol=1e-9, atol=1e-11)
    fresh = trainer()  # same seed (it is not part of the state), other weights
    with torch.no_grad():
        fresh.controller.critic.W.zero_()
    other = FusedTrainer(fresh)
    other.load_state_dict(fused.state_dict())
    for _ in range(5):
        ref.learn_step()
    other.learn(5)
    assert_same_state(ref, other, rtol=1e-9, atol=1e-11)


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        (lambda t: setattr(t.adhdp, "settings", dataclasses.replace(t.adhdp.settings, replay=8)), "replay"),
        (lambda t: setattr(t.adhdp.settings, "critic_rule", "rls"), "critic_rule"),
        (lambda t: setattr(t.adhdp.settings, "bellman", "other"), "bellman"),
        (lambda t: setattr(t.adhdp, "_P", torch.eye(2)), "_P"),
        (lambda t: setattr(t.controller.output_map, "output", "other"), "output"),
        (lambda t: t.controller.to(torch.float32), "dtype"),
    ],
)
def test_an_uncovered_configuration_raises_a_clear_error_and_fast_trainer_falls_back(change, reason):
    t = trainer()
    change(t)
    with pytest.raises(FusedUnsupported, match=reason):
        check_supported(t)
    assert fast_trainer(t) is t


@pytest.mark.parametrize("critic", ["linear_xu", "quadratic"])
def test_a_model_the_fused_step_does_not_know_is_refused(critic):
    with pytest.raises(FusedUnsupported, match="critic of type"):
        FusedTrainer(trainer(critic=critic))


@pytest.mark.slow
def test_the_compiled_step_equals_the_autograd_step():
    """torch.compile of the whole step (about a minute of compilation on CPU)."""
    run_side_by_side({"n": 32, "explore": 0.1}, steps=30, compile=True)  # lanes 16: blocks of 16
    ref, fused = trainer(n=32), FusedTrainer(trainer(n=32), compile=True, unroll=4)
    for _ in range(12):
        ref.learn_step()
    fused.learn(12)  # 3 calls of 4 unrolled steps
    assert_same_state(ref, fused, rtol=1e-9, atol=1e-11)
    run_side_by_side({"critic": "raw", "actor": "raw", "lr_critic": 1e200}, steps=20, rtol=1e-6, atol=0,
                     compile=True)  # the divergence guard  # fmt: skip
