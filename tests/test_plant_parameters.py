"""A plant's physical parameters as tensors (EulerLagrangePlant.with_parameters): the same numbers
as the plant built with them, and compiled graphs that hold none of them, so that every true plant of
a model-error sweep runs one graph."""

import pytest
import torch

from slvsc_torch.build import build_controller, build_plant, build_trainer, graph_key
from slvsc_torch.compiling import private_copy
from slvsc_torch.evaluation import protocol
from slvsc_torch.learning.adhdp import ADHDP
from slvsc_torch.plants import Acrobot, CartPole, Pendulum, TripleLinkCartPole, TwoLinkArm
from tests.conftest import small_config

PLANTS = [
    CartPole(),
    CartPole(equations="printed"),
    CartPole(equations="florian"),
    Pendulum(b=0.1),
    TwoLinkArm(b=0.2),
    Acrobot(),
    TripleLinkCartPole(),
]


def _batch(plant, dtype, n=64):
    g = torch.Generator().manual_seed(0)
    x = 0.2 * torch.randn(n, len(plant.state_names), generator=g, dtype=dtype)
    a = plant.input_limits[0] * torch.randn(n, plant.n_inputs, generator=g, dtype=dtype)
    return x, a


@pytest.mark.parametrize("plant", PLANTS, ids=lambda p: f"{type(p).__name__}-{getattr(p, 'equations', '')}")
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_a_plant_with_its_parameters_bound_as_tensors_steps_to_the_same_bits(plant, dtype):
    bound = plant.with_parameters(plant.parameter_tensors())
    assert all(isinstance(getattr(bound, k), torch.Tensor) for k in plant.parameter_names())
    x, a = _batch(plant, dtype)
    out = bound.step(x, a)
    assert out.dtype == dtype
    assert torch.equal(out, plant.step(x, a))


@pytest.mark.parametrize(
    "make, name, value",
    [(CartPole, "m_c", 2.0), (CartPole, "l", 0.8), (Pendulum, "l", 1.5), (TwoLinkArm, "m2", 2.0),
     (TripleLinkCartPole, "m1", 0.6), (TripleLinkCartPole, "L2", 0.4)],
)  # fmt: skip
def test_binding_other_values_gives_the_plant_built_with_them(make, name, value):
    # the derived constants (the cart-pole's total mass and m l, the triple link's h, J, a_ij) are
    # recomputed from the bound values, not kept from the nominal plant
    nominal, true = make(), make(**{name: value})
    values = {**nominal.parameter_tensors(), name: torch.tensor(value, dtype=torch.float64)}
    bound = nominal.with_parameters(values)
    x, a = _batch(nominal, torch.float64)
    torch.testing.assert_close(bound.step(x, a), true.step(x, a), rtol=1e-13, atol=1e-13)
    assert not torch.allclose(nominal.step(x, a), true.step(x, a))
    assert isinstance(getattr(nominal, name), float)  # binding leaves the nominal plant as it was


def _recording():
    """A dynamo backend that keeps each captured graph's code (with its subgraphs: the body of a
    ``while_loop``) and runs the graph as it is."""
    codes: list[str] = []

    def backend(gm, example_inputs):
        text = gm.print_readable(print_output=False, include_stride=True, include_device=True)
        codes.append("\n".join(line for line in text.splitlines() if not line.strip().startswith("#")))
        return gm.forward

    return codes, backend


def _rule(m_c: float, eager: bool = False):
    cfg = small_config(dtype="float64", learners=8, **{"plant.m_c": m_c, "plant.l": 0.5 + 0.1 * m_c})
    plant = build_plant(cfg)
    rule = build_trainer(cfg, plant, build_controller(cfg, plant)).rule
    rule.eager = eager  # False: the step as compiled (the plant's parameters from the state)
    return rule


def test_one_learning_graph_serves_every_true_plant():
    nominal, true = _rule(1.0), _rule(3.0)
    codes, backend = _recording()
    # each its own code object, so that dynamo traces each (compile_step does the same)
    kw = dict(backend=backend, fullgraph=True, dynamic=False)
    step_nominal = torch.compile(private_copy(ADHDP.step).__get__(nominal), **kw)
    step_true = torch.compile(private_copy(ADHDP.step).__get__(true), **kw)
    step_nominal(nominal.init_state())
    step_true(true.init_state())
    assert len(codes) == 2 and codes[0] == codes[1]  # no number of either plant in its graph
    # the nominal plant's graph, given the true plant's state, steps the true plant (the eager
    # step, which calls the true plant itself, is the reference)
    reference = _rule(3.0, eager=True)
    state, eager = true.init_state(), reference.init_state()
    for _ in range(20):
        state, eager = step_nominal(state)[0], reference.step(eager)[0]
    assert len(codes) == 2  # and was not traced again for it
    assert torch.equal(state["x"], eager["x"])
    torch.testing.assert_close(state["params"], eager["params"], rtol=0, atol=0)
    assert not torch.equal(eager["x"], _steps(_rule(1.0, eager=True), 20)["x"])  # the plants differ


def _steps(rule, k):
    state = rule.init_state()
    for _ in range(k):
        state = rule.step(state)[0]
    return state


def test_one_evaluation_graph_serves_every_true_plant(monkeypatch):
    codes, backend = _recording()
    monkeypatch.setattr(  # compile_step's private copy of the code, with the recording backend
        protocol,
        "compile_step",
        lambda fn, share=None: torch.compile(
            private_copy(fn), backend=backend, fullgraph=True, dynamic=False
        ),
    )
    cfg = small_config(dtype="float64", learners=8, **{"eval.episode_s": 3.0, "eval.settle_s": 1.0})
    results = []
    for l in (0.5, 0.9):
        plant = build_plant(small_config(**{"plant.l": l}))
        controller = build_controller(cfg, plant)
        kw = dict(episodes=2, episode_s=3.0, settle_s=1.0, seed=1, dtype=torch.float64)
        compiled = protocol.evaluate(controller, plant, compile=True, **kw)
        eager = protocol.evaluate(controller, plant, compile=False, **kw)
        assert torch.equal(compiled.failed, eager.failed)
        torch.testing.assert_close(compiled.max_abs, eager.max_abs, rtol=1e-12, atol=1e-12)
        results.append(eager.max_abs)
    assert len(codes) == 2 and codes[0] == codes[1]  # one graph per evaluation, and the same
    assert not torch.equal(results[0], results[1])


def test_runs_that_differ_only_in_the_plants_parameters_share_their_compiled_marker():
    key = graph_key(small_config())
    assert graph_key(small_config(**{"plant.m_c": 2.0, "plant.mu_c": 0.01})) == key
    assert graph_key(small_config(**{"plant.equations": "printed"})) != key
    assert graph_key(small_config(**{"plant.tau": 0.01})) != key  # the sampling period is not a parameter


def test_a_checkpoint_saved_before_the_parameters_joined_the_state_still_loads():
    rule = _rule(1.0)
    from slvsc_torch.learning.trainer import Trainer

    trainer = Trainer(rule)
    trainer.learn_step()
    old = {k: v for k, v in trainer.state_dict().items() if k != "plant"}
    fresh = Trainer(rule)
    fresh.load_state_dict(old)
    assert torch.equal(fresh.x, trainer.x)
    assert fresh.state["plant"].keys() == trainer.state["plant"].keys()
