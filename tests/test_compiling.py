"""Compiling the step: each compiled step has its own dynamo cache, and the compiled graph depends on
the model structure and shapes only, not on the seed or the float settings (one compile per shape)."""

import pytest
import torch

from slvsc_torch.compiling import compile_step
from tests.test_engine import make_trainer


def _inductor(name: str) -> int:
    """An inductor counter, read afresh (a compile may replace the counters' dictionaries)."""
    return torch._dynamo.utils.counters["inductor"][name]


def test_a_process_may_compile_more_steps_than_dynamos_recompile_limit():
    # dynamo keeps one cache per code object and fullgraph=True makes a recompile past the limit an
    # error; every Trainer and evaluation builds its step from the same code, with other constants
    def scale(c):
        return lambda x: x * c

    with torch._dynamo.config.patch(recompile_limit=1):
        outputs = [compile_step(scale(float(c)))(torch.ones(3)) for c in range(3)]
    assert [o[0].item() for o in outputs] == [0.0, 1.0, 2.0]


def test_another_seed_and_other_float_settings_reuse_the_compiled_graph():
    first = make_trainer("linear-surface", compile=True, seed=0)
    first.warm_up()
    before = _inductor("fxgraph_cache_hit")
    other = make_trainer("linear-surface", compile=True, seed=9, gamma=0.8, lr_critic=0.07, lr_actor=0.01)
    other.warm_up()
    assert _inductor("fxgraph_cache_hit") > before  # inductor's cache served the second trainer's graph
    other.learn_step()
    first.learn_step()
    assert not torch.equal(first.x, other.x)  # and each still runs with its own seed and settings


@pytest.mark.slow  # compiles a graph of its own (about 80 s on 2 cores)
def test_a_step_that_differs_only_inside_the_loop_is_not_served_another_steps_graph():
    # the learning step is the body of a while_loop, which compiling.py marks cacheable: the caches'
    # key must then cover the body. Holding the action model on a failing step changes the body alone.
    first = make_trainer("linear-surface", compile=True)
    first.warm_up()
    hits, misses = _inductor("fxgraph_cache_hit"), _inductor("fxgraph_cache_miss")
    other = make_trainer("linear-surface", compile=True, actor_on_failure=False)
    other.warm_up()
    assert _inductor("fxgraph_cache_hit") == hits and _inductor("fxgraph_cache_miss") > misses
    eager = make_trainer("linear-surface", actor_on_failure=False)
    for _ in range(40):
        other.learn_step(), eager.learn_step()
    assert eager.failures.sum() > 0
    torch.testing.assert_close(other.state["params"]["actor"]["W"], eager.state["params"]["actor"]["W"])


def test_a_plant_on_the_generic_euler_lagrange_solve_compiles_into_a_cacheable_graph():
    # torch.linalg.solve's error check is an effect, which inductor's cache refuses: every run of
    # such a plant would compile from cold (base.py uses solve_ex)
    from slvsc_torch.plants import Pendulum

    plant = Pendulum()  # no closed-form accelerations: the generic D^-1 (u - C q' - phi)
    bypassed = _inductor("fxgraph_cache_bypass")
    step = compile_step(lambda x, a: plant.step(x, a))
    x = step(torch.full((5, 2), 0.1), torch.ones(5, 1))
    assert _inductor("fxgraph_cache_bypass") == bypassed
    torch.testing.assert_close(x, plant.step(torch.full((5, 2), 0.1), torch.ones(5, 1)))
