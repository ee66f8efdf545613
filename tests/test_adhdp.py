"""The online rule of Eq. (15)-(18), checked against oracles written out in this file, and the trial
mechanics of the learning step (restarts, divergence, independence of learners)."""

import numpy as np
import pytest
import torch

from slvsc_torch.control import OutputMap, SelfLearningController
from slvsc_torch.control.actor import MLPActor, SurfaceActor
from slvsc_torch.control.critic import MLPCritic, RBFCritic
from slvsc_torch.learning.adhdp import ADHDP, ADHDPSettings
from slvsc_torch.learning.trainer import Trainer
from slvsc_torch.plants import CartPole
from tests.test_models import controller

F, C0, DELTA, CENTERS, SPAN = 10.0, 10.0, (2.0, 12.0), 3, 2.0
GAMMA, LC, LA, COST = 0.9, 0.05, 0.07, 10.0

# Three transitions written out: state, applied force, utility of the next state, failed?
X = [[0.05, 0.1, -0.2, 0.3], [-0.02, -0.4, 0.1, 0.0], [0.08, 0.0, 0.5, -0.2]]
U_APPLIED = [[10.0], [-10.0], [10.0]]
U_NEXT = [0.0, 1.0, 1.0]
FAILED = [False, True, False]


# the plain rule of Eq. (15)-(18): no exploration, the action model updated on every step
PLAIN = {"actor_explore": 0.0, "actor_update_on_failure": True}


def rule_for(ctrl, **settings) -> ADHDP:
    st = ADHDPSettings(
        **{"gamma": GAMMA, "lr_critic": LC, "lr_actor": LA, "failure_cost": COST, **PLAIN, **settings}
    )
    return ADHDP(ctrl, CartPole(), st, seed=0, dtype=torch.float64)


def hand_psi(x) -> np.ndarray:
    """Gaussian RBFs on a 3 x 3 grid over z = s / delta, written out (features.RBFGrid's definition)."""
    x = np.asarray(x, dtype=float)
    z = np.clip([(C0 * x[0] + x[2]) / DELTA[0], (C0 * x[1] + x[3]) / DELTA[1]], -SPAN, SPAN)
    grid = np.linspace(-SPAN, SPAN, CENTERS)
    sigma = 2 * SPAN / (CENTERS - 1)
    g = [np.exp(-((z[d] - grid) ** 2) / (2 * sigma**2)) for d in range(2)]
    return np.array([g[0][i] * g[1][j] for i in range(CENTERS) for j in range(CENTERS)])


def hand_z(x) -> np.ndarray:
    return np.array([(C0 * x[0] + x[2]) / DELTA[0], (C0 * x[1] + x[3]) / DELTA[1]])


def linear_surface_controller(n=3, forces=(F,)):
    m = len(forces)
    c, a = RBFCritic(n, 2, n_inputs=m, centers=CENTERS, span=SPAN), SurfaceActor(n, 2, n_inputs=m)
    c.init_parameters(5, torch.arange(n), 100, 0.3)
    a.init_parameters(5, torch.arange(n), 200, 0.3)
    return SelfLearningController(c, a, OutputMap(F if m == 1 else list(forces)), C0, list(DELTA)).double()


def reversed_controller():
    """``linear_surface_controller()`` with learner 0's critic scoring the forces the other way round."""
    ctrl = linear_surface_controller()
    with torch.no_grad():
        ctrl.critic.W[0, CENTERS**2 :] *= -1
    return ctrl


def transitions():
    x = torch.tensor(X, dtype=torch.float64)
    u = torch.tensor(U_APPLIED, dtype=torch.float64)
    return x, u, CartPole().step(x, u), torch.tensor(U_NEXT, dtype=torch.float64), torch.tensor(FAILED)


def test_one_learning_step_is_eq_15_to_18_computed_by_hand():
    """Bellman error with gamma, failure target, critic step (Eq. 16), and the action step (Eq. 18)
    through dJ/du and the straight-through derivative F (1 - tanh^2 v), each by hand."""
    ctrl = linear_surface_controller()
    rule = rule_for(ctrl)
    x, u, x_next, U, failed = transitions()
    Wc0 = ctrl.critic.W.detach().numpy().copy()
    Wa0 = ctrl.actor.W.detach().numpy()[:, 0, :].copy()
    out = rule.update(rule.init_state(), x, u, x_next, U, failed)
    K = CENTERS**2
    for i in range(3):
        psi, psi_next = hand_psi(X[i]), hand_psi(x_next[i].numpy())
        phi = np.concatenate([psi, psi * U_APPLIED[i][0] / F])
        u_next = F if Wa0[i] @ hand_z(x_next[i].numpy()) >= 0 else -F  # Section 5.2's clamp
        J_next = Wc0[i] @ np.concatenate([psi_next, psi_next * u_next / F])
        target = COST if FAILED[i] else U_NEXT[i] + GAMMA * J_next  # Eq. (13): B J = U + gamma J
        J = Wc0[i] @ phi
        e_c = J - target  # Eq. (15)
        Wc1 = Wc0[i] - LC * e_c * phi  # Eq. (16): W - l_c dE_c/dW, dE_c/dW = e_c phi
        z = hand_z(X[i])
        v = Wa0[i] @ z
        u_a = F if v >= 0 else -F
        J_a = Wc1 @ np.concatenate([psi, psi * u_a / F])  # Eq. (17), with the critic just updated
        dJ_du = Wc1[K:] @ psi / F
        du_dv = F * (1 - np.tanh(v) ** 2)  # straight-through: the gradient of F tanh(v)
        Wa1 = Wa0[i] - LA * J_a * dJ_du * du_dv * z  # Eq. (18): descent on E_a = J^2 / 2
        np.testing.assert_allclose(out["stats"]["J"][i].item(), J, rtol=1e-12)
        np.testing.assert_allclose(out["stats"]["e_c"][i].item(), e_c, rtol=1e-12)
        np.testing.assert_allclose(out["stats"]["e_a"][i].item(), J_a, rtol=1e-12)
        np.testing.assert_allclose(out["params"]["critic"]["W"][i].numpy(), Wc1, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(out["params"]["actor"]["W"][i, 0].numpy(), Wa1, rtol=1e-12, atol=1e-15)


def test_a_failed_steps_target_is_exactly_the_failure_cost_and_another_steps_is_u_plus_gamma_j():
    ctrl = linear_surface_controller()
    rule = rule_for(ctrl)
    x, u, x_next, U, failed = transitions()
    params, h = ctrl.parameters_dict(), rule.init_state()["hyper"]
    target = rule._target(h, params["critic"], params["actor"], x_next, U, failed)
    J_next = ctrl.J(x_next, ctrl.act(x_next))
    assert target[1].item() == COST
    assert target[0].item() == U_NEXT[0] + GAMMA * J_next[0].item()
    assert target[2].item() == U_NEXT[2] + GAMMA * J_next[2].item()
    other = rule_for(ctrl, failure_cost=None)
    no_terminal = other._target(
        other.init_state()["hyper"], params["critic"], params["actor"], x_next, U, failed
    )
    assert no_terminal[1].item() == U_NEXT[1] + GAMMA * J_next[1].item()


def mlp(p, z):
    """One hidden tanh layer, written out: w2 . tanh(W1 z + b1) + b2 (for one learner)."""
    return torch.tanh(z @ p["W1"].T + p["b1"]) @ p["w2"].T + p["b2"]


def test_the_mlp_step_is_the_gradient_of_the_loss_written_out():
    """The MLP critic and action model take the step of plain autograd on Eq. (15) and (17)."""
    n = 3
    c, a = MLPCritic(n, 2, hidden=4), MLPActor(n, 2, hidden=4)
    c.init_parameters(2, torch.arange(n), 100, 0.5)
    a.init_parameters(2, torch.arange(n), 200, 0.5)
    ctrl = SelfLearningController(c, a, OutputMap(F), C0, list(DELTA)).double()
    rule = rule_for(ctrl)
    x, u, x_next, U, failed = transitions()
    delta = torch.tensor(DELTA, dtype=torch.float64)
    out = rule.update(rule.init_state(), x, u, x_next, U, failed)
    for i in range(n):
        pc = {k.removeprefix("net."): v[i].detach().clone().requires_grad_() for k, v in c.named_parameters()}
        pa = {k.removeprefix("net."): v[i].detach().clone().requires_grad_() for k, v in a.named_parameters()}
        z, z_next = (C0 * x[i, :2] + x[i, 2:]) / delta, (C0 * x_next[i, :2] + x_next[i, 2:]) / delta
        with torch.no_grad():
            u_next = torch.where(mlp(pa, z_next) >= 0, F, -F)
            J_next = mlp(pc, torch.cat([z_next, u_next / F]))
            target = COST if FAILED[i] else U_NEXT[i] + GAMMA * J_next
        E_c = 0.5 * (mlp(pc, torch.cat([z, u[i] / F])) - target) ** 2
        grads = dict(zip(pc, torch.autograd.grad(E_c.sum(), list(pc.values())), strict=True))
        pc1 = {k: (v - LC * grads[k]).detach() for k, v in pc.items()}
        v = mlp(pa, z)
        u_st = torch.where(v >= 0, F, -F).detach() + F * torch.tanh(v) - (F * torch.tanh(v)).detach()
        E_a = 0.5 * mlp(pc1, torch.cat([z, u_st / F])) ** 2
        grads_a = dict(zip(pa, torch.autograd.grad(E_a.sum(), list(pa.values())), strict=True))
        for k in pc:
            torch.testing.assert_close(out["params"]["critic"]["net." + k][i], pc1[k], rtol=1e-12, atol=1e-14)
            want = pa[k] - LA * grads_a[k]
            torch.testing.assert_close(
                out["params"]["actor"]["net." + k][i], want.detach(), rtol=1e-12, atol=1e-14
            )


@pytest.mark.parametrize(
    ("critic", "actor"), [("rbf", "linear"), ("mlp", "mlp"), ("raw", "raw"), ("rbf", "greedy")]
)
def test_batched_update_equals_the_update_of_each_learner_alone(critic, actor):
    n = 5
    settings = dict(critic_cycles=2, actor_cycles=2)
    batched = controller(critic, actor, n=n)
    x, u, x_next, U, failed = (t.repeat(2, *[1] * (t.dim() - 1))[:n] for t in transitions())
    rule = rule_for(batched, **settings)
    out = rule.update(rule.init_state(), x, u, x_next, U, failed)
    for i in range(n):
        one = batched.select(i)
        r1 = rule_for(one, **settings)
        s = slice(i, i + 1)
        o1 = r1.update(r1.init_state(), x[s], u[s], x_next[s], U[s], failed[s])
        for kind in ("critic", "actor"):
            for name, w in o1["params"][kind].items():
                torch.testing.assert_close(out["params"][kind][name][s], w, msg=name)


def test_a_nan_in_one_learner_marks_it_diverged_and_leaves_the_others_untouched():
    ctrl, ref = controller("rbf", "linear", n=3), controller("rbf", "linear", n=3)
    x, u, x_next, U, failed = transitions()
    x_bad = x.clone()
    x_bad[1, 0] = float("nan")
    rule, ref_rule = rule_for(ctrl), rule_for(ref)
    out = rule.update(rule.init_state(), x_bad, u, x_next, U, failed)
    want = ref_rule.update(ref_rule.init_state(), x, u, x_next, U, failed)
    assert out["diverged"].tolist() == [False, True, False]
    assert torch.equal(out["params"]["critic"]["W"][1], ctrl.critic.W[1].detach())  # kept, not NaN
    for kind in ("critic", "actor"):
        torch.testing.assert_close(out["params"][kind]["W"][[0, 2]], want["params"][kind]["W"][[0, 2]])


def trainer(n, seed=0, **kw):
    ctrl = controller("rbf", "linear", n=n, seed=seed)
    rule = ADHDP(
        ctrl, CartPole(), ADHDPSettings(**{"failure_cost": 20.0, **PLAIN, **kw}), seed=seed,
        dtype=torch.float64,
    )  # fmt: skip
    return Trainer(rule)


def test_a_learners_trajectory_does_not_depend_on_how_many_learners_run():
    small, big = trainer(3), trainer(8)
    for _ in range(200):
        small.learn_step()
        big.learn_step()
    torch.testing.assert_close(small.x, big.x[:3], rtol=1e-9, atol=1e-12)
    W_small, W_big = small.state["params"]["critic"]["W"], big.state["params"]["critic"]["W"]
    torch.testing.assert_close(W_small, W_big[:3], rtol=1e-9, atol=1e-12)
    assert torch.equal(small.failures, big.failures[:3])


def test_a_failure_restarts_the_plant_from_the_initial_distribution_and_is_counted():
    t = trainer(16)
    for _ in range(300):
        before = t.failures.clone()
        out = t.learn_step(record=True)
        assert torch.equal(t.failures - before, out["failed"].long())
        restarted = t.x[out["failed"]]  # theta0 ~ U[-0.1, 0.1], the other states 0
        assert (restarted[:, 1:] == 0).all() and (restarted[:, 0].abs() <= 0.1).all()
    assert t.failures.sum() > 0  # an untrained controller drops the pole in 6 s


@pytest.mark.parametrize("on_failure", [True, False])
def test_the_action_model_learns_on_a_failing_step_only_when_asked_to(on_failure):
    t = trainer(16, actor_update_on_failure=on_failure)
    moved_on_failure = moved_otherwise = 0
    for _ in range(300):
        before = t.state["params"]["actor"]["W"]
        out = t.learn_step(record=True)
        moved = (t.state["params"]["actor"]["W"] != before).flatten(1).any(-1)
        moved_on_failure += int((moved & out["failed"]).sum())
        moved_otherwise += int((moved & ~out["failed"]).sum())
    assert t.failures.sum() > 0 and moved_otherwise > 0
    assert (moved_on_failure > 0) == on_failure


def test_learning_off_leaves_the_weights_at_their_initial_values():
    t = trainer(4)
    W0 = t.controller.critic.W.detach().clone()
    for _ in range(20):
        t.learn_step(learn=False)
    assert torch.equal(t.state["params"]["critic"]["W"], W0)


def test_same_seed_gives_bit_identical_learning_and_another_seed_does_not():
    a, b, c = trainer(5, seed=3), trainer(5, seed=3), trainer(5, seed=4)
    for _ in range(100):
        a.learn_step()
        b.learn_step()
        c.learn_step()
    assert torch.equal(a.state["params"]["critic"]["W"], b.state["params"]["critic"]["W"])
    assert torch.equal(a.x, b.x)
    assert not torch.equal(a.x, c.x)


@pytest.mark.parametrize("on_failure", [True, False])
@pytest.mark.parametrize("eager", [True, False])
def test_inner_cycles_repeat_each_update_on_the_same_transition(eager, on_failure):
    """``critic_cycles`` critic and ``actor_cycles`` action steps per sampling step, at the constant
    step sizes, each on the same transition with the target recomputed; a failing learner's action
    model is held when asked to. Written out by hand."""
    K = 4
    ctrl = linear_surface_controller()
    rule = rule_for(ctrl, critic_cycles=K, actor_cycles=K, actor_update_on_failure=on_failure)
    rule.eager = eager
    x, u, x_next, U, failed = transitions()
    state = rule.init_state()
    Wc0 = ctrl.critic.W.detach().numpy().copy()
    Wa0 = ctrl.actor.W.detach().numpy()[:, 0, :].copy()
    out = rule.update(state, x, u, x_next, U, failed)
    K2 = CENTERS**2
    for i in range(3):
        psi, psi_next = hand_psi(X[i]), hand_psi(x_next[i].numpy())
        phi = np.concatenate([psi, psi * U_APPLIED[i][0] / F])
        u_next = F if Wa0[i] @ hand_z(x_next[i].numpy()) >= 0 else -F
        phi_next = np.concatenate([psi_next, psi_next * u_next / F])
        Wc = Wc0[i].copy()
        for _ in range(K):
            target = COST if FAILED[i] else U_NEXT[i] + GAMMA * Wc @ phi_next  # held, recomputed
            Wc = Wc - LC * (Wc @ phi - target) * phi
        Wa, z = Wa0[i].copy(), hand_z(X[i])
        for _ in range(0 if FAILED[i] and not on_failure else K):
            v = Wa @ z
            J_a = Wc @ np.concatenate([psi, psi * (F if v >= 0 else -F) / F])
            Wa = Wa - LA * J_a * (Wc[K2:] @ psi / F) * F * (1 - np.tanh(v) ** 2) * z
        np.testing.assert_allclose(out["params"]["critic"]["W"][i].numpy(), Wc, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(out["params"]["actor"]["W"][i, 0].numpy(), Wa, rtol=1e-12, atol=1e-15)


def test_exploration_limited_to_the_start_of_each_trial_flips_there_and_nowhere_else():
    """``actor_explore_s``: with every force flipped (``actor_explore=1``), the applied force is the
    opposite of the action model's while the trial under way is shorter than ``actor_explore_s`` (2.5
    sampling steps: its steps 0, 1 and 2), and the action model's own after; a restart flips again."""
    ctrl = linear_surface_controller()
    rule = rule_for(ctrl, actor_explore=1.0, actor_explore_s=2.5 * CartPole().tau)
    state, seen = rule.init_state(), []
    for _ in range(60):
        own = ctrl.act(state["x"])
        early = state["trial_steps"] < 3
        state, rec = rule.step(state, learn=False)
        torch.testing.assert_close(rec["u"], torch.where(early.unsqueeze(-1), -own, own), rtol=0, atol=0)
        seen.append(early)
    seen = torch.stack(seen)
    assert seen.any() and (~seen).any()  # both kinds of step were checked
    assert seen[3:].any()  # a restart (trial_steps back to 0) flipped again


def test_default_exploration_limit_is_the_papers_30_s_so_a_30_s_run_flips_all_along():
    """The default ``actor_explore_s`` (30 s, the paper's learning time): a trial's last step of a 30-s
    run (step 1499 at 0.02 s) still flips, and a step of a trial that has lasted 30 s does not."""
    ctrl = linear_surface_controller()
    rule = rule_for(ctrl, actor_explore=1.0)
    assert rule.settings.actor_explore_s == 30.0
    state = rule.init_state()
    own = ctrl.act(state["x"])
    for trial_steps, flipped in ((1499, True), (1500, False)):
        at = dict(state, trial_steps=torch.full_like(state["trial_steps"], trial_steps))
        _, rec = rule.step(at, learn=False)
        torch.testing.assert_close(rec["u"], -own if flipped else own, rtol=0, atol=0)


@pytest.mark.parametrize("trial_s", [29.98, 30.0])
def test_once_a_trials_flips_stop_the_action_model_moves_only_where_the_critic_prefers_the_other_force(
    trial_s,
):
    """After ``actor_explore_s`` (30 s) of a trial, Eq. (18) is kept only where ``J(x, -u) < J(x, u)``,
    which for this critic (``J = Wc . [psi, psi u / F]``) is ``(Wc[K:] . psi) u > 0``, by hand; the
    other learners' action models stay where they were. Before 30 s every learner takes Eq. (18)."""

    ctrl = reversed_controller()
    rule = rule_for(ctrl, actor_explore=1e-12)  # flips that never happen, so the transitions are fixed
    x, u, x_next, U, failed = transitions()
    Wa0 = ctrl.actor.W.detach().numpy()[:, 0, :].copy()
    state = rule.init_state()
    state["trial_steps"] = torch.full_like(state["trial_steps"], round(trial_s / CartPole().tau))
    out = rule.update(state, x, u, x_next, U, failed)
    # Eq. (18) as written
    full = rule_for(reversed_controller()).update(rule.init_state(), x, u, x_next, U, failed)
    K, kept = CENTERS**2, []
    for i in range(3):
        psi, z = hand_psi(X[i]), hand_z(X[i])
        Wc1 = out["params"]["critic"]["W"][i].numpy()  # Eq. (16), checked by hand above
        u_a = F if Wa0[i] @ z >= 0 else -F
        prefers_other = (Wc1[K:] @ psi) * u_a > 0  # J(x, u) - J(x, -u) = 2 (Wc[K:] . psi) u / F
        kept.append(prefers_other or trial_s < 30.0)
        want = full["params"]["actor"]["W"][i, 0].numpy() if kept[-1] else Wa0[i]
        np.testing.assert_allclose(out["params"]["actor"]["W"][i, 0].numpy(), want, rtol=1e-12, atol=1e-15)
        assert np.abs(full["params"]["actor"]["W"][i, 0].numpy() - Wa0[i]).max() > 1e-6  # Eq. (18) moves it
    assert trial_s < 30.0 or 0 < sum(kept) < 3  # both kinds of learner were checked


def test_without_flips_a_trial_past_actor_explore_s_still_takes_eq_18_as_written():
    """``actor_explore=0`` (no flips): there is no greedy phase, so 31 s into a trial the update is
    Eq. (18) as written, the one with no time limit at all; with flips (of probability ``1e-12``) the
    same transitions take the greedy update, which differs for learner 0 (its critic reversed)."""

    x, u, x_next, U, failed = transitions()
    out = {}
    for name, settings in {
        "no flips": {"actor_explore": 0.0, "actor_explore_s": 30.0},
        "no limit": {"actor_explore": 0.0, "actor_explore_s": None},
        "flips": {"actor_explore": 1e-12, "actor_explore_s": 30.0},
    }.items():
        rule = rule_for(reversed_controller(), **settings)
        state = rule.init_state()
        state["trial_steps"] = torch.full_like(state["trial_steps"], round(31.0 / CartPole().tau))
        out[name] = rule.update(state, x, u, x_next, U, failed)["params"]["actor"]["W"]
    assert torch.equal(out["no flips"], out["no limit"])
    assert not torch.equal(out["flips"], out["no limit"])


def test_with_two_actuators_each_keeps_eq_18_only_where_the_critic_prefers_its_own_other_force():
    """Two actuators after 30 s of a trial: ``J(x, u) - J(x, u with u_i -> -u_i)`` is
    ``2 (Wc_i . psi) u_i / F_i``, with ``Wc_i`` actuator ``i``'s block of the critic, by hand. Actuator
    ``i``'s row of ``Wa`` takes Eq. (18)'s step where that is positive and stays where it is not (its
    force reads its own row alone); each actuator's mask is its own."""
    forces = [F, 4.0]

    x, _, x_next, U, failed = transitions()
    u = torch.tensor([[10.0, 4.0], [-10.0, 4.0], [10.0, -4.0]], dtype=torch.float64)
    ctrl = linear_surface_controller(forces=forces)
    rule = rule_for(ctrl, actor_explore=1e-12)
    Wa0 = ctrl.actor.W.detach().numpy().copy()
    state = rule.init_state()
    state["trial_steps"] = torch.full_like(state["trial_steps"], round(31.0 / CartPole().tau))
    out = rule.update(state, x, u, x_next, U, failed)
    full = rule_for(linear_surface_controller(forces=forces)).update(
        rule.init_state(), x, u, x_next, U, failed
    )  # Eq. (18) as written
    K, kept = CENTERS**2, []
    for n in range(3):
        psi, z = hand_psi(X[n]), hand_z(X[n])
        Wc1 = out["params"]["critic"]["W"][n].numpy()
        for i in range(2):
            u_i = forces[i] if Wa0[n, i] @ z >= 0 else -forces[i]
            kept.append((Wc1[(1 + i) * K : (2 + i) * K] @ psi) * u_i > 0)
            got, eq18 = out["params"]["actor"]["W"][n, i].numpy(), full["params"]["actor"]["W"][n, i].numpy()
            np.testing.assert_allclose(got, eq18 if kept[-1] else Wa0[n, i], rtol=1e-12, atol=1e-15)
            assert np.abs(eq18 - Wa0[n, i]).max() > 1e-6
    assert 0 < sum(kept) < 6  # both kinds of actuator were checked


def test_a_trial_that_lasts_restart_s_starts_again_from_the_box_without_a_failure():
    """``restart_s``: after ``restart_s / tau`` steps (3 here) with no failure, the learner's plant is
    at a fresh start (the one a failure at that step would draw), ``trial_steps`` is 0 again, no
    failure is counted, and the step's update used the state reached (no failure target)."""
    tau = CartPole().tau
    plain = rule_for(linear_surface_controller(), actor_explore=0.0)
    timed = rule_for(linear_surface_controller(), actor_explore=0.0, restart_s=3 * tau)
    a, b = plain.init_state(), timed.init_state()
    for _ in range(3):
        a, rec_a = plain.step(a)
        b, rec_b = timed.step(b)
        assert not rec_a["failed"].any()  # the plain run's first three steps hold
        torch.testing.assert_close(rec_b["x"], rec_a["x"], rtol=0, atol=0)  # the same transitions
        for model in ("critic", "actor"):  # the same updates: the restart bootstraps as a step does
            torch.testing.assert_close(b["params"][model]["W"], a["params"][model]["W"], rtol=0, atol=0)
    fresh = timed.fresh_states(b["seed"], b["step"], b["ids"])
    torch.testing.assert_close(b["x"], fresh, rtol=0, atol=0)
    assert not torch.equal(b["x"], a["x"])
    assert b["trial_steps"].tolist() == [0, 0, 0] and a["trial_steps"].tolist() == [3, 3, 3]
    assert b["failures"].tolist() == [0, 0, 0]
    b, _ = timed.step(b)
    assert b["trial_steps"].tolist() == [1, 1, 1]  # the next trial runs on


def test_restart_s_is_range_checked_and_left_out_of_si_and_wangs_trials():
    from slvsc_torch.config import Config, ConfigError, rule_settings

    with pytest.raises(ConfigError, match=r"restart_s=0\.0 is not allowed"):
        ADHDPSettings(restart_s=0.0).check()
    cfg = Config(restart_s=5.0)
    assert rule_settings(cfg).restart_s == 5.0
    cfg.protocol.name = "trials"
    assert rule_settings(cfg).restart_s is None
