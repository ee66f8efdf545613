"""The learning engine (``learning/adhdp.py``, autograd through ``torch.func``) computes the pinned
reference numbers for every model pair and option, and its compiled step computes what its eager step
computes.

The reference numbers (``tests/data/engine_reference_6aaab76.pt``) were made by the autograd
``Trainer`` + ``ADHDP`` of commit 6aaab76 (``tests/data/gen_engine_reference.py``), in float64. The
file also holds four cases of options since deleted (``residual-cycles``, ``replay``, ``rls``,
``actor-loss-J-explore``: ``critic.bellman=residual``, replay, ``critic.rule=rls``, ``actor.loss=J``);
they are not run.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from torch.utils._pytree import tree_flatten

from slvsc_torch.control import ACTORS, CRITICS, OutputMap, SelfLearningController
from slvsc_torch.learning.adhdp import ADHDP, ADHDPSettings
from slvsc_torch.learning.trainer import Trainer
from slvsc_torch.noise import Noise
from slvsc_torch.plants import CartPole
from tests.test_models import build_model

REF = Path(__file__).parent / "data" / "engine_reference_6aaab76.pt"
CASES = {
    "linear-surface": dict(critic="rbf", actor="surface"),
    "linear-linear": dict(critic="rbf", actor="linear"),
    "raw-raw": dict(critic="raw", actor="raw"),
    "mlp-mlp": dict(critic="mlp", actor="mlp"),
    "mlp-surface": dict(critic="mlp", actor="surface"),
    "linear-mlp": dict(critic="rbf", actor="mlp"),
    "linear_xu-surface": dict(critic="rbf_xu", actor="surface"),
    "quadratic-surface": dict(critic="quadratic", actor="surface"),
    "linear-greedy": dict(critic="rbf", actor="greedy"),
    "hold-on-failure-no-cost": dict(critic="rbf", actor="linear", actor_update_on_failure=False, failure_cost=None),  # noqa: E501
    "tanh-output": dict(critic="rbf", actor="surface", output="tanh"),
    "identity-gradient": dict(critic="rbf", actor="linear", gradient="identity", lr_actor=0.3),
}  # fmt: skip
N, STEPS, SEED = 6, 60, 3
HALF = [0.15, 0.5, 0.3, 0.5]


def make_trainer(case: str, dtype=torch.float64, compile=False, seed=SEED, block=N, **settings) -> Trainer:
    kw = {**CASES[case], **settings}
    critic, actor = kw.pop("critic"), kw.pop("actor")
    output, gradient = kw.pop("output", "bang_bang"), kw.pop("gradient", "tanh")
    kw = {
        "failure_cost": 10.0,
        "actor_explore": 0.0,
        "actor_update_on_failure": True,
        **kw,
    }  # the references' rule
    sizes = {"dim": 2, "state_dim": 4, "n_inputs": 1, "centers": 5, "span": 2.5, "hidden": 4}
    c = build_model(CRITICS[critic], N, **sizes)
    a = None if actor == "greedy" else build_model(ACTORS[actor], N, **sizes)
    c.init_parameters(seed, torch.arange(N), 100, 0.1)
    if a is not None:
        a.init_parameters(seed, torch.arange(N), 200, 0.1)
    ctrl = SelfLearningController(c, a, OutputMap(10.0, output, gradient), 10.0, [2.0, 12.0]).to(dtype)
    rule = ADHDP(ctrl, CartPole(init_half_width=HALF), ADHDPSettings(**kw), seed=seed, dtype=dtype)
    return Trainer(rule, compile=compile, block=block)


def run(trainer: Trainer) -> dict:
    rec = {k: [] for k in ("J", "e_c", "e_a", "failed", "U")}
    for _ in range(STEPS):
        r = trainer.learn_step(record=True)
        for k in rec:
            rec[k].append(r[k])
    return {k: torch.stack(v) for k, v in rec.items()}


@pytest.fixture(scope="module")
def reference():
    return torch.load(REF, weights_only=True)


@pytest.mark.parametrize("case", list(CASES))
def test_the_engine_gives_the_reference_numbers(case, reference):
    ref = reference[case]
    t = make_trainer(case)
    rec = run(t)
    assert torch.equal(rec["failed"], ref["failed"]) and torch.equal(t.failures, ref["failures"])
    assert torch.equal(t.diverged, ref["diverged"])
    assert t.failures.sum() > 0  # the case exercises restarts and the failure target
    for key in ("J", "e_c", "e_a", "U"):
        torch.testing.assert_close(rec[key], ref[key], rtol=1e-9, atol=1e-11, msg=key)
    torch.testing.assert_close(t.x, ref["x"], rtol=1e-9, atol=1e-11)
    weights = {k: v for k, v in t.write_back().state_dict().items() if k != "delta"}
    assert weights.keys() == ref["weights"].keys()
    for name, w in weights.items():  # action models carry an actuator axis (N, m, ...); the reference not
        torch.testing.assert_close(w, ref["weights"][name].view(w.shape), rtol=1e-9, atol=1e-11, msg=name)


# the default's flips, in each trial's first 10 steps, and its greedy action-model updates after them
FLIPS = {"actor_explore": 0.2, "actor_explore_s": 10 * CartPole().tau}


# each case compiles its own graph (about 45 s from a cold inductor cache on 2 cores): the MLP is slow
@pytest.mark.parametrize("case", ["linear-surface", pytest.param("mlp-mlp", marks=pytest.mark.slow)])
def test_the_compiled_step_computes_what_the_eager_step_computes(case):
    # the compiled one steps its 6 learners in two blocks of 3 (one graph)
    eager, compiled = make_trainer(case, **FLIPS), make_trainer(case, compile=True, block=3, **FLIPS)
    a, b = run(eager), run(compiled)
    assert compiled.compile_s > 0
    assert (eager.state["trial_steps"] >= 10).any()  # a trial reached its greedy phase
    assert torch.equal(a["failed"], b["failed"])
    for key in ("J", "e_c", "e_a"):
        torch.testing.assert_close(b[key], a[key], rtol=1e-9, atol=1e-11, msg=key)
    for kind, params in eager.state["params"].items():
        for name, w in params.items():
            torch.testing.assert_close(compiled.state["params"][kind][name], w, rtol=1e-9, atol=1e-11)


def test_one_compiled_call_of_k_steps_computes_k_eager_steps():
    """``learn_steps(k)`` loops inside the compiled graph: any split of a run into calls gives the
    eager step's states, learner 0's trajectory and each call's last record (the graph of the test
    above, blocks of 3 learners: no compile of its own)."""
    eager = make_trainer("linear-surface", **FLIPS)
    compiled = make_trainer("linear-surface", compile=True, block=3, **FLIPS)
    done = 0
    for k in (7, 1, 13, 0, 39):
        rows, rec = compiled.learn_steps(k)
        assert rows.shape == (k, 4) and (rec is None) == (k == 0)
        for i in range(k):
            want = eager.learn_step(record=True)
            torch.testing.assert_close(rows[i], eager.x[0], rtol=1e-9, atol=1e-11)
        if k:
            for key in ("x", "J", "e_c", "e_a", "u"):
                torch.testing.assert_close(rec[key], want[key], rtol=1e-9, atol=1e-11, msg=key)
            assert torch.equal(rec["failed"], want["failed"])
        done += k
    assert compiled.step_count == eager.step_count == done and eager.failures.sum() > 0
    assert torch.equal(compiled.failures, eager.failures)
    for kind, params in eager.state["params"].items():
        for name, w in params.items():
            torch.testing.assert_close(compiled.state["params"][kind][name], w, rtol=1e-9, atol=1e-11)
    with pytest.raises(ValueError, match="k=51 is not allowed"):
        compiled.learn_steps(51)


@pytest.mark.parametrize(
    "case, settings",
    [
        ("linear-surface", {"noise": Noise(actuator_uniform=0.1, sensor_uniform=0.05)}),
        ("mlp-mlp", {"actor_explore": 0.2}),
        ("linear-surface", {"critic_cycles": 3, "actor_cycles": 2}),
    ],
)
def test_learners_stepped_in_blocks_are_the_same_learners_stepped_together(case, settings):
    """Each learner's draws (restarts, exploration, noise) hash its own number, so stepping the
    6 learners in blocks of 4 and 2 changes no bit of any learner's states, weights or records."""
    whole, blocks = make_trainer(case, **settings), make_trainer(case, block=4, **settings)
    for k in (7, 0, 23):
        (rows_w, rec_w), (rows_b, rec_b) = whole.learn_steps(k), blocks.learn_steps(k)
        assert torch.equal(rows_w, rows_b)
        assert (rec_w is None) == (rec_b is None) == (k == 0)
        for key in () if rec_w is None else rec_w:
            assert torch.equal(rec_w[key], rec_b[key]), key
    assert whole.failures.sum() > 0  # restarts were drawn
    flat_w, flat_b = tree_flatten(whole.state)[0], tree_flatten(blocks.state)[0]
    assert len(flat_w) == len(flat_b) and all(torch.equal(a, b) for a, b in zip(flat_w, flat_b, strict=True))


def test_a_checkpoint_saved_before_the_learners_numbers_joined_the_state_numbers_them_0_to_n():
    trainer = make_trainer("linear-surface")
    trainer.learn_steps(5)
    old = {k: v for k, v in trainer.state_dict().items() if k != "ids"}
    fresh = make_trainer("linear-surface")
    fresh.load_state_dict(old)
    assert torch.equal(fresh.state["ids"], torch.arange(N))
    fresh.learn_steps(20), trainer.learn_steps(20)
    assert torch.equal(fresh.x, trainer.x) and trainer.failures.sum() > 0


@pytest.mark.parametrize("settings", [{}, {"restart_s": 1.0}])
def test_no_two_leaves_of_a_fresh_state_are_one_tensor(settings):
    """The compiled step carries the state's leaves through a ``while_loop``, which refuses a tensor
    carried twice (a replay run's ``writes``, an option since deleted, once shared ``step``'s zero and
    could not compile)."""
    leaves = tree_flatten(make_trainer("linear-surface", **settings).state)[0]
    assert len({id(t) for t in leaves}) == len(leaves)


@pytest.mark.slow  # compiles its own graph (about a minute on 2 cores)
def test_the_compiled_step_runs_the_inner_cycles_as_the_eager_step_does():
    """Several cycles per sampling step are a Python loop eager and a ``while_loop`` in the compiled
    graph: the same numbers."""
    inner = dict(critic_cycles=6, actor_cycles=4)
    eager, compiled = (
        make_trainer("linear-surface", **inner),
        make_trainer("linear-surface", compile=True, **inner),
    )
    a, b = run(eager), run(compiled)
    assert torch.equal(a["failed"], b["failed"]) and a["failed"].any()
    for key in ("J", "e_c", "e_a"):
        torch.testing.assert_close(b[key], a[key], rtol=1e-9, atol=1e-11, msg=key)
    for kind, params in eager.state["params"].items():
        for name, w in params.items():
            torch.testing.assert_close(compiled.state["params"][kind][name], w, rtol=1e-9, atol=1e-11)
