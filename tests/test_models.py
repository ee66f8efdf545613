"""Critic, action model and output map of Section 4.2 and 5.2."""

import inspect

import pytest
import torch

from slvsc_torch.control import ACTORS, CRITICS, OutputMap, SelfLearningController
from slvsc_torch.control.critic import LinearCritic, RawLinearCritic

F = 10.0


def build_model(cls, n_learners, **available):
    """``cls(n_learners, ...)`` with the constructor arguments it names, taken from ``available``."""
    names = list(inspect.signature(cls).parameters)[1:]
    return cls(n_learners, **{k: available[k] for k in names if k in available})


def controller(critic="linear", actor="linear", n=3, seed=0, gradient="tanh", dtype=torch.float64, m=1):
    sizes = {"dim": 2, "state_dim": 4, "n_inputs": m, "centers": 7, "span": 3.0, "hidden": 6}
    c = build_model(CRITICS[critic], n, **sizes)
    a = None if actor == "greedy" else build_model(ACTORS[actor], n, **sizes)
    c.init_parameters(seed, torch.arange(n), 100, 0.1)
    if a is not None:
        a.init_parameters(seed, torch.arange(n), 200, 0.1)
    omega = OutputMap([F, 2 * F][:m] if m <= 2 else [F] * m, "bang_bang", gradient)
    return SelfLearningController(c, a, omega, 10.0, [2.0, 24.0]).to(dtype)


def test_raw_linear_critic_has_the_same_minimizing_action_in_every_state():
    ctrl = controller(critic="raw", actor="greedy", n=4)
    x = 0.2 * torch.randn(4, 500, 4, dtype=torch.float64)
    u = ctrl.greedy_action(x)
    assert (u == u[:, :1]).all()  # one action per learner, whatever the state


def test_linear_rbf_critic_can_prefer_different_actions_in_different_states():
    ctrl = controller(critic="linear", actor="greedy", n=1)
    K = ctrl.critic.features.n_features
    with torch.no_grad():
        ctrl.critic.W.zero_()
        z1 = ctrl.critic.features.grid  # dJ/du proportional to sign(s1): push against s1
        w = torch.sign(z1).repeat_interleave(7)  # feature index k = 7 * i1 + i2
        ctrl.critic.W[0, K:] = w
    x = torch.tensor([[[0.1, 0, 0, 0], [-0.1, 0, 0, 0]]], dtype=torch.float64)
    u = ctrl.greedy_action(x)
    assert u[0, 0, 0] == -F and u[0, 1, 0] == F


def test_bang_bang_output_is_in_omega_and_follows_the_sign_of_v():
    omap = OutputMap(F)
    v = torch.tensor([-2.0, -1e-9, 0.0, 3.0])
    assert omap.hard(v).tolist() == [-F, -F, F, F]  # Section 5.2: >= 0 gives +10


def test_hard_clamp_alone_gives_no_gradient_but_straight_through_does():
    v = torch.tensor([0.3, -0.7], requires_grad=True)
    assert not OutputMap(F).hard(v).requires_grad  # the clamp of Section 5.2 is flat
    (g_st,) = torch.autograd.grad(OutputMap(F)(v).sum(), v)
    assert torch.allclose(g_st, F * (1 - torch.tanh(v.detach()) ** 2))


def test_a_gradient_reaches_the_action_weights_through_critic_and_output_map():
    for actor in ("linear", "mlp", "raw"):
        ctrl = controller(actor=actor)
        x = 0.1 * torch.randn(3, 4, dtype=torch.float64)
        E_a = 0.5 * (ctrl.J(x, ctrl.action(x)) ** 2).sum()  # Eq. (17)
        grads = torch.autograd.grad(E_a, list(ctrl.actor.parameters()))
        assert any(g.abs().sum() > 0 for g in grads), actor


def test_greedy_action_picks_the_lower_critic_value():
    ctrl = controller(critic="mlp", actor="greedy", n=5)
    x = 0.2 * torch.randn(5, 64, 4, dtype=torch.float64)
    u = ctrl.greedy_action(x)
    J_minus = ctrl.J(x, torch.full_like(x[..., :1], -F))
    J_plus = ctrl.J(x, torch.full_like(x[..., :1], F))
    expected = torch.where(J_plus < J_minus, F, -F)
    assert torch.equal(u[..., 0], expected.to(u.dtype))


def test_selected_learner_gives_the_batched_models_numbers():
    ctrl = controller(critic="mlp", actor="mlp", n=4)
    x = 0.1 * torch.randn(4, 7, 4, dtype=torch.float64)
    one = ctrl.select(2)
    assert torch.equal(one.act(x[2:3]), ctrl.act(x)[2:3])
    assert torch.equal(one.J(x[2:3], ctrl.act(x)[2:3]), ctrl.J(x, ctrl.act(x))[2:3])


def test_initial_weights_of_a_learner_do_not_depend_on_how_many_learners_run():
    small = LinearCritic(3, 2)
    big = LinearCritic(10, 2)
    small.init_parameters(7, torch.arange(3), 100, 0.1)
    big.init_parameters(7, torch.arange(10), 100, 0.1)
    assert torch.equal(small.W, big.W[:3])
    raw = RawLinearCritic(2, 4)
    raw.init_parameters(7, torch.arange(2), 100, 0.1)
    assert raw.W.std() > 0


@pytest.mark.parametrize("actor", sorted(ACTORS))
def test_every_action_model_gives_one_switching_law_per_actuator(actor):
    ctrl = controller(critic="linear", actor=actor, n=3, m=2)
    x = 0.3 * torch.randn(3, 5, 4, dtype=torch.float64)
    u = ctrl.act(x)
    assert u.shape == (3, 5, 2)
    assert set(u[..., 0].unique().tolist()) <= {-F, F} and set(u[..., 1].unique().tolist()) <= {-2 * F, 2 * F}


@pytest.mark.parametrize("critic", sorted(CRITICS))
def test_every_critic_sees_every_actuators_force(critic):
    ctrl = controller(critic=critic, actor="surface", n=2, m=2)
    x = 0.3 * torch.randn(2, 5, 4, dtype=torch.float64)
    u = torch.full((2, 5, 2), F, dtype=torch.float64)
    flip_second = u * torch.tensor([1.0, -1.0], dtype=torch.float64)
    assert not torch.allclose(ctrl.J(x, u), ctrl.J(x, flip_second))


def test_greedy_action_scores_every_vertex_of_omega():
    ctrl = controller(critic="mlp", actor="greedy", n=2, m=2)
    x = 0.2 * torch.randn(2, 16, 4, dtype=torch.float64)
    vertices = [(-F, -2 * F), (-F, 2 * F), (F, -2 * F), (F, 2 * F)]
    scores = torch.stack(
        [ctrl.J(x, torch.tensor(v, dtype=torch.float64).expand(2, 16, 2)) for v in vertices], -1
    )
    best = torch.tensor(vertices, dtype=torch.float64)[scores.argmin(-1)]
    assert torch.equal(ctrl.greedy_action(x), best)
