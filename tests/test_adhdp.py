"""The online rule of Eq. (15)-(18) and the batched trainer."""

import math

import pytest
import torch

from slvsc_torch.learning.adhdp import ADHDP, ADHDPSettings
from slvsc_torch.learning.trainer import Trainer
from slvsc_torch.plants import CartPole
from tests.test_models import controller

LIMITS = [math.radians(12), 2.4, math.inf, math.inf]


def transition(n, seed=0):
    g = torch.Generator().manual_seed(seed)
    x = 0.1 * torch.randn(n, 4, generator=g, dtype=torch.float64)
    u = torch.where(torch.rand(n, 1, generator=g) < 0.5, -10.0, 10.0).to(torch.float64)
    x_next = CartPole().step(x, u)
    U = (torch.rand(n, generator=g) < 0.5).to(torch.float64)
    failed = torch.rand(n, generator=g) < 0.3
    return x, u, x_next, U, failed


@pytest.mark.parametrize(
    ("critic", "actor"), [("linear", "linear"), ("mlp", "mlp"), ("raw", "raw"), ("linear", "greedy")]
)
@pytest.mark.parametrize("bellman", ["semi_gradient", "residual"])
def test_batched_update_equals_the_update_of_each_learner_alone(critic, actor, bellman):
    n = 5
    settings = ADHDPSettings(critic_cycles=2, actor_cycles=2, bellman=bellman)
    batched = controller(critic, actor, n=n)
    alone = [batched.select(i) for i in range(n)]
    x, u, x_next, U, failed = transition(n)
    ADHDP(batched, settings).update(x, u, x_next, U, failed)
    for i, one in enumerate(alone):
        s = slice(i, i + 1)
        ADHDP(one, settings).update(x[s], u[s], x_next[s], U[s], failed[s])
        for (name, p_b), p_1 in zip(batched.state_dict().items(), one.state_dict().values(), strict=True):
            torch.testing.assert_close(p_b[s] if p_b.dim() and p_b.shape[0] == n else p_b, p_1, msg=name)


def test_semi_gradient_critic_step_is_minus_lc_times_ec_times_features():
    ctrl = controller("linear", "linear", n=2)
    x, u, x_next, U, failed = transition(2)
    rule = ADHDP(ctrl, ADHDPSettings(lr_critic=0.03))
    W0 = ctrl.critic.W.detach().clone()
    target = rule.critic_targets(x_next, U, failed)
    with torch.no_grad():
        phi = torch.cat([f := ctrl.critic.features(ctrl.observe(x, "s")), f * u / 10.0], -1)
        e_c = (phi * W0).sum(-1) - target
    rule.update(x, u, x_next, U, failed)
    torch.testing.assert_close(ctrl.critic.W.detach(), W0 - 0.03 * e_c.unsqueeze(-1) * phi)


def test_failed_step_targets_the_failure_cost_without_bootstrap():
    ctrl = controller("linear", "linear", n=3)
    x, u, x_next, U, _ = transition(3)
    failed = torch.tensor([True, False, True])
    target = ADHDP(ctrl, ADHDPSettings(failure_cost=20.0)).critic_targets(x_next, U, failed)
    assert target[0] == 20.0 and target[2] == 20.0 and target[1] != 20.0
    no_terminal = ADHDP(ctrl, ADHDPSettings(failure_cost=None)).critic_targets(x_next, U, failed)
    assert (no_terminal != 20.0).all()


def test_a_nan_in_one_learner_marks_it_diverged_and_leaves_the_others_untouched():
    n = 4
    ctrl = controller("linear", "linear", n=n)
    ref = controller("linear", "linear", n=n)
    x, u, x_next, U, failed = transition(n)
    x_bad = x.clone()
    x_bad[1, 0] = float("nan")
    rule = ADHDP(ctrl, ADHDPSettings())
    W_before = ctrl.critic.W.detach().clone()
    rule.update(x_bad, u, x_next, U, failed)
    ADHDP(ref, ADHDPSettings()).update(x, u, x_next, U, failed)
    assert rule.diverged.tolist() == [False, True, False, False]
    assert torch.equal(ctrl.critic.W[1], W_before[1])  # kept, not NaN
    assert torch.isfinite(ctrl.critic.W).all() and torch.isfinite(ctrl.actor.W).all()
    keep = [0, 2, 3]
    torch.testing.assert_close(ctrl.critic.W[keep], ref.critic.W[keep])
    torch.testing.assert_close(ctrl.actor.W[keep], ref.actor.W[keep])


def trainer(n, seed=0, **kw):
    ctrl = controller("linear", "linear", n=n, seed=seed)
    return Trainer(
        CartPole(), ctrl, ADHDP(ctrl, ADHDPSettings(**kw)), seed, [0.1, 0, 0, 0], LIMITS, torch.float64
    )


def test_a_learners_trajectory_does_not_depend_on_how_many_learners_run():
    small, big = trainer(3), trainer(8)
    for _ in range(200):
        small.learn_step()
        big.learn_step()
    torch.testing.assert_close(small.x, big.x[:3], rtol=1e-9, atol=1e-12)
    torch.testing.assert_close(small.controller.critic.W, big.controller.critic.W[:3], rtol=1e-9, atol=1e-12)
    assert torch.equal(small.failures, big.failures[:3])


def test_a_failure_restarts_the_plant_from_the_initial_distribution_and_is_counted():
    t = trainer(16)
    for _ in range(300):
        t.learn_step()
        assert (t.x[:, 0].abs() <= math.radians(12)).all()
    assert t.failures.sum() > 0  # an untrained controller drops the pole in 6 s


@pytest.mark.parametrize("on_failure", [True, False])
def test_the_action_model_learns_on_a_failing_step_only_when_asked_to(on_failure):
    t = trainer(16, actor_on_failure=on_failure)
    moved_on_failure = moved_otherwise = 0
    for _ in range(300):
        before = t.controller.actor.W.detach().clone()
        out = t.learn_step(record=True)
        moved = (t.controller.actor.W.detach() != before).any(-1)
        moved_on_failure += int((moved & out["failed"]).sum())
        moved_otherwise += int((moved & ~out["failed"]).sum())
    assert t.failures.sum() > 0 and moved_otherwise > 0
    assert (moved_on_failure > 0) == on_failure


def test_learning_off_leaves_the_weights_at_their_initial_values():
    t = trainer(4)
    W0 = t.controller.critic.W.detach().clone()
    for _ in range(20):
        t.learn_step(learn=False)
    assert torch.equal(t.controller.critic.W, W0)


def test_same_seed_gives_bit_identical_learning():
    a, b = trainer(5, seed=3), trainer(5, seed=3)
    for _ in range(100):
        a.learn_step()
        b.learn_step()
    assert torch.equal(a.controller.critic.W, b.controller.critic.W)
    assert torch.equal(a.x, b.x)


@pytest.mark.parametrize("critic", ["linear", "linear_xu", "quadratic"])
def test_rls_critic_is_the_regularized_lstd_fixed_point(critic):
    """critic_rule='rls' after K transitions under a fixed policy equals the batch LSTD solution
    ``(sum f (f - gamma f')^T + I / p0) w = sum f r + w0 / p0``."""
    n, k, p0 = 3, 40, 2.0
    ctrl = controller(critic, "surface", n=n)
    w0 = ctrl.critic.W.detach().double().clone()
    st = ADHDPSettings(critic_rule="rls", rls_p0=p0, lr_actor=0.0, gamma=0.9, failure_cost=5.0)
    ad = ADHDP(ctrl, st)
    A = torch.eye(w0.shape[1], dtype=torch.float64).repeat(n, 1, 1) / p0
    b = w0 / p0
    for step in range(k):
        x, u, x_next, U, failed = (
            t.to(torch.float32) if t.is_floating_point() else t for t in transition(n, step)
        )
        with torch.no_grad():
            f = ad._phi(x, u).double()
            fn = torch.where(failed.unsqueeze(-1), 0.0, ad._phi(x_next, ctrl.act(x_next)).double())
            r = torch.where(failed, 5.0, U.double())
        A += f.unsqueeze(-1) * (f - 0.9 * fn).unsqueeze(-2)
        b += f * r.unsqueeze(-1)
        ad.update(x, u, x_next, U, failed)
    w_lstd = torch.linalg.solve(A, b.unsqueeze(-1)).squeeze(-1)
    torch.testing.assert_close(ctrl.critic.W.detach().double(), w_lstd, rtol=1e-3, atol=1e-3)
