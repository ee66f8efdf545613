"""``rule=si_wang``: Si and Wang's direct HDP as the Si lab's MATLAB cart-pole code runs it.

An oracle (one sampling step written out in numpy from the code's loops, line by line, beside the
library's step) and one test per row of issue 35's table: what the critic sees, its error, the order in
a step, the initial weights and redraws, the redraw rule, the critic-only rescaling, the stepwise step
sizes, and the protocol's cap.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from slvsc_torch.build import build_controller, build_plant, build_rule, compose
from slvsc_torch.errors import ConfigError
from slvsc_torch.learning import si_wang
from slvsc_torch.learning.si_wang import SiWangSettings, redraw_due, stepwise_rate

# the library's state order (theta, y, theta', y'); the code's NF in that order
NF = np.array([math.radians(12.0), 2.4, math.radians(120.0), 1.5])
ALPHA, TC, TA, NCRIT, NACT, MAG = 0.95, 0.05, 0.005, 50, 100, 10.0


def bsig(q):
    return (1.0 - np.exp(-q)) / (1.0 + np.exp(-q))


def cartpole_model(x, force):
    """The Si lab's cartpole_model.m, in the library's state order."""
    g, length, m_cart, m_pend, fc, fp = 9.8, 0.5, 1.0, 0.1, 5e-4, 2e-6
    angle, distance, angular_vel, vel = x
    total_m, momt_pend = m_cart + m_pend, m_pend * length
    hforce = momt_pend * angular_vel**2 * math.sin(angle)
    part_num = -force - hforce + fc * np.sign(vel)
    denom = length * (4 / 3 - m_pend * math.cos(angle) ** 2 / total_m)
    num = g * math.sin(angle) + math.cos(angle) * part_num / total_m - fp * angular_vel / momt_pend
    acc_ang = num / denom
    acc = (force + hforce - momt_pend * acc_ang * math.cos(angle) - fc * np.sign(vel)) / total_m
    return np.array([angular_vel, vel, acc_ang, acc])


def rk4(x, force, h=0.02):  # the stand-in for their ode45
    k1 = cartpole_model(x, force)
    k2 = cartpole_model(x + 0.5 * h * k1, force)
    k3 = cartpole_model(x + 0.5 * h * k2, force)
    k4 = cartpole_model(x + h * k3, force)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def oracle_step(wc1, wc2, wa1, wa2, state, Jprev, lfts, continuous=False):
    """One pass of the code's ``while (lfts < Tit)`` body for one learner, its variable names kept:
    ``wc1`` (5, 6), ``wc2`` (6,), ``wa1`` (4, 6), ``wa2`` (6,). ``continuous``: the force is ``MAG v``
    (He, Ni and Fu's voltage-driven triple link's form, ``rule.output=continuous``), not the code's
    ``MAG sign(v)``."""
    wc1, wc2, wa1, wa2 = (w.copy() for w in (wc1, wc2, wa1, wa2))
    inputs = state / NF
    newAction = bsig(bsig(inputs @ wa1) @ wa2)  # the v left by the last step's action cycles
    u = MAG * newAction if continuous else MAG * (1.0 if newAction >= 0 else -1.0)
    newSt = rk4(state, u)
    inputs = newSt / NF
    g = bsig(inputs @ wa1)
    newAction = bsig(g @ wa2)
    inp = np.append(inputs, newAction)
    p = bsig(inp @ wc1)
    J = p @ wc2
    failure = abs(newSt[0]) > math.radians(12.0) or abs(newSt[1]) > 2.4
    reinf = -1.0 if failure else 0.0
    lc = la = 0.3
    for k in range(1, lfts + 1):  # the code's schedule, iterated from the trial's start
        if k % 5 == 0:
            lc, la = lc - 0.05, la - 0.05
        lc = 0.005 if lc < 0.01 else lc
        la = 0.005 if la < 0.01 else la
    cyc = 0
    ecrit = ALPHA * J - (Jprev - reinf)
    Ec = 0.5 * ecrit**2
    while Ec > TC and cyc <= NCRIT:
        gradEcJ = ALPHA * ecrit
        gradqwc1 = np.append(inputs, newAction)
        for i in range(6):
            wc1[:, i] = wc1[:, i] - lc * gradEcJ * wc2[i] * 0.5 * (1 - p[i] ** 2) * gradqwc1
        wc2 = wc2 - lc * gradEcJ * p
        p = bsig(np.append(inputs, newAction) @ wc1)
        J = p @ wc2
        cyc += 1
        ecrit = ALPHA * J - (Jprev - reinf)
        Ec = 0.5 * ecrit**2
    critic_cycles = cyc
    if np.abs(wc1).max() > 1.5:
        wc1 = wc1 / np.abs(wc1).max()
    if np.abs(wc2).max() > 1.5:
        wc2 = wc2 / np.abs(wc2).max()
    cyc = 0
    eact = J
    Ea = 0.5 * eact**2
    while Ea > TA and cyc <= NACT:
        graduv = 0.5 * (1 - newAction**2)
        gradJu = sum(wc2[i] * 0.5 * (1 - p[i] ** 2) * wc1[4, i] for i in range(6))
        for i in range(6):
            wa1[:, i] = wa1[:, i] - la * eact * gradJu * graduv * wa2[i] * 0.5 * (1 - g[i] ** 2) * inputs
        wa2 = wa2 - la * eact * gradJu * graduv * g
        g = bsig(inputs @ wa1)
        newAction = bsig(g @ wa2)
        p = bsig(np.append(inputs, newAction) @ wc1)
        J = p @ wc2
        cyc += 1
        eact = J
        Ea = 0.5 * eact**2
    return {"wc1": wc1, "wc2": wc2, "wa1": wa1, "wa2": wa2, "x": newSt, "J": J, "failure": failure,
            "newAction": newAction, "cycles": (critic_cycles, cyc)}  # fmt: skip


def make_rule(n, *overrides):
    cfg = compose(["rule=si_wang", f"learners={n}", "compile=never", *overrides])
    plant = build_plant(cfg)
    rule = build_rule(cfg, plant, build_controller(cfg, plant))
    rule.eager = True
    return rule


# states (theta, y, theta', y'), J_prev and the step within the trial (lfts) of four learners: one about
# to fail, two mid-trial (one with a large J_prev), one at the step where the step size hits its floor
CASES = [
    ([0.20, 0.3, 0.6, 0.1], 0.4, 3),
    ([0.02, -0.5, -0.3, 0.4], -0.8, 7),
    ([-0.05, 1.0, 0.2, -0.7], 0.9, 25),
    ([0.01, 0.0, 0.1, 0.0], 0.1, 30),
]


@pytest.mark.parametrize("output", ["sign", "continuous"])
@pytest.mark.parametrize("scale", [1.0, 2.5])  # 2.5: weights past 1.5 (the critic's rescaling)
def test_one_step_of_the_rule_is_the_codes_step_computed_by_hand(scale, output):
    n = len(CASES)
    rule = make_rule(n, f"rule.output={output}")
    state = rule.init_state()
    rs = np.random.default_rng(7)
    W = {
        "critic": {"W1": rs.uniform(-1, 1, (n, 6, 5)) * scale, "w2": rs.uniform(-1, 1, (n, 6)) * scale},
        "actor": {"W1": rs.uniform(-1, 1, (n, 6, 4)), "w2": rs.uniform(-1, 1, (n, 1, 6))},
    }
    state["params"] = {k: {name: torch.from_numpy(w) for name, w in v.items()} for k, v in W.items()}
    state["x"] = torch.tensor([c[0] for c in CASES], dtype=torch.float64)
    state["J_prev"] = torch.tensor([c[1] for c in CASES], dtype=torch.float64)
    state["trial_steps"] = torch.tensor([c[2] - 1 for c in CASES])
    state["history"] = torch.tensor([[100, 200, 300, 400, 500, 600]] * n)  # no redraw (tested below)
    new, rec = rule.step(state)
    seen_failure = seen_cycles = False
    for i, (x, J_prev, lfts) in enumerate(CASES):
        c, a = W["critic"], W["actor"]
        want = oracle_step(c["W1"][i].T, c["w2"][i], a["W1"][i].T, a["w2"][i, 0], np.array(x), J_prev, lfts,
                           output == "continuous")  # fmt: skip
        got = new["params"]
        np.testing.assert_allclose(got["critic"]["W1"][i].numpy().T, want["wc1"], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(got["critic"]["w2"][i].numpy(), want["wc2"], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(got["actor"]["W1"][i].numpy().T, want["wa1"], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(got["actor"]["w2"][i, 0].numpy(), want["wa2"], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(rec["x"][i].numpy(), want["x"], rtol=1e-12, atol=1e-14)
        assert bool(rec["failed"][i]) == want["failure"]
        assert float(rec["v"][i]) == pytest.approx(want["newAction"], rel=1e-9, abs=1e-12)
        if want["failure"]:
            seen_failure = True
            assert new["x"][i].abs().max() == 0 and int(new["trial_steps"][i]) == 0
            assert int(new["history"][i, -1]) == lfts
        else:
            assert float(new["J_prev"][i]) == pytest.approx(want["J"], rel=1e-9, abs=1e-12)
            np.testing.assert_allclose(new["x"][i].numpy(), want["x"], rtol=1e-12)
            assert int(new["trial_steps"][i]) == lfts
        seen_cycles |= min(want["cycles"]) > 0
    assert seen_failure and seen_cycles  # the cases reach a failure and both inner loops


def test_the_critic_sees_the_continuous_v_and_the_plant_gets_F_sign_v():
    rule = make_rule(3)
    state = rule.init_state()
    new, rec = rule.step(state)
    v = rec["v"]
    assert ((v.abs() > 0) & (v.abs() < 1)).all()  # continuous, not +/-1
    z = rec["x"] / rule.controller.critic.divisor
    pa, pc = state["params"]["actor"], state["params"]["critic"]
    v0, _ = si_wang.actor_forward(pa, state["x"] / rule.controller.critic.divisor)
    assert torch.equal(rec["u"][:, 0], torch.where(v0[:, 0] >= 0, 10.0, -10.0).double())
    J, _ = si_wang.critic_forward(pc, z, v.unsqueeze(-1))
    assert torch.allclose(rec["J"], J)


@pytest.mark.parametrize("rule_name", ["si_wang", "grhdp"])  # GrHDP shares applied_force
def test_rule_output_continuous_applies_F_v_where_sign_applies_F_sign_v(rule_name):
    """The same learners at the same states: ``rule.output=sign`` gives the plant ``F sign(v)``,
    ``continuous`` gives ``F v``, so flipping the option changes the force applied."""
    forces = {}
    for output in ("sign", "continuous"):
        cfg = compose([f"rule={rule_name}", "learners=5", "seed=1", "compile=never", f"rule.output={output}"])
        plant = build_plant(cfg)
        rule = build_rule(cfg, plant, build_controller(cfg, plant))
        state = rule.init_state()
        state["x"] = 0.02 * torch.randn(5, 4, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
        _, rec = rule.step(state, learn=False)
        v, _ = si_wang.actor_forward(state["params"]["actor"], state["x"] / rule.divisor)
        want = 10.0 * v[:, 0] if output == "continuous" else torch.where(v[:, 0] >= 0, 10.0, -10.0).double()
        torch.testing.assert_close(rec["u"][:, 0], want, rtol=1e-15, atol=0)
        forces[output] = rec["u"][:, 0]
    assert (forces["sign"] - forces["continuous"]).abs().min() > 0.01


def test_rule_output_is_sign_or_continuous():
    with pytest.raises(
        ConfigError, match=r"^rule.output='bang' is not known; allowed: \['continuous', 'sign'\]$"
    ):
        compose(["rule=si_wang", "rule.output=bang"])
    with pytest.raises(ConfigError, match=r"^rule.output=1 is not allowed; it must be str$"):
        compose(["rule=grhdp", "rule.output=1"])


def test_the_critic_error_is_alpha_J_minus_J_prev_minus_r():
    J, J_prev, r = torch.tensor([0.3]), torch.tensor([0.5]), torch.tensor([-1.0])
    assert float(si_wang.backward_bellman_error(J, J_prev, r, 0.95)) == pytest.approx(0.95 * 0.3 - 1.5)


def test_the_step_sizes_fall_stepwise_from_0_3_by_0_05_every_5_steps_to_0_005():
    k = torch.arange(1, 41)
    lr = stepwise_rate(k, SiWangSettings()).numpy()
    want = [0.3] * 4 + [0.25] * 5 + [0.2] * 5 + [0.15] * 5 + [0.1] * 5 + [0.05] * 5 + [0.005] * 11
    np.testing.assert_allclose(lr, want, atol=1e-12)


def test_weights_start_uniform_in_minus_one_one():
    rule = make_rule(200)
    w = torch.cat([t.flatten() for m in rule.init_state()["params"].values() for t in m.values()])
    assert w.abs().max() <= 1.0 and w.min() < -0.95 and w.max() > 0.95
    assert abs(float(w.mean())) < 0.05 and float(w.std()) == pytest.approx(1 / math.sqrt(3), rel=0.05)


def test_the_redraw_rule_reads_the_last_6_trial_lengths_with_adjacent_differences_of_at_most_5():
    s = SiWangSettings()
    h = torch.tensor([[0, 0, 0, 0, 0, 3], [10, 14, 19, 24, 20, 17], [10, 14, 20, 24, 20, 17],
                      [100, 105, 100, 95, 100, 105]])  # fmt: skip
    assert redraw_due(h, s).tolist() == [True, True, False, True]


def test_a_failure_appends_its_length_and_a_stuck_history_redraws_both_networks_keeping_it():
    rule = make_rule(2)
    state = rule.init_state()
    state["x"] = torch.tensor([[0.2094, 0.0, 2.0, 0.0], [0.0, 0.0, 0.0, 0.0]], dtype=torch.float64)
    state["history"] = torch.tensor([[1, 2, 3, 4, 5, 6], [1, 2, 3, 4, 5, 6]])
    state["trial_steps"] = torch.tensor([6, 6])
    new, rec = rule.step(state)
    assert rec["failed"].tolist() == [True, False]
    assert new["history"].tolist() == [[2, 3, 4, 5, 6, 7], [1, 2, 3, 4, 5, 6]]  # kept, not cleared
    assert new["reinits"].tolist() == [1, 0]
    second = torch.ones(2, dtype=torch.long)  # each learner's second draw
    for kind, stream in (("critic", si_wang.STREAM_CRITIC), ("actor", si_wang.STREAM_ACTOR)):
        fresh = rule.draw(state["seed"], state["ids"], second, state["params"][kind], stream)
        for name, w in new["params"][kind].items():
            assert torch.equal(w[0], fresh[name][0]) and not torch.equal(w[1], fresh[name][1])


def test_only_the_critic_is_rescaled():
    rule = make_rule(1)
    state = rule.init_state()
    state["params"]["actor"] = {k: 3.0 * w for k, w in state["params"]["actor"].items()}
    state["params"]["critic"] = {k: 3.0 * w for k, w in state["params"]["critic"].items()}
    new, _ = rule.step(state)
    assert all(float(w.abs().max()) <= 1.0 + 1e-12 for w in new["params"]["critic"].values())
    assert float(new["params"]["actor"]["W1"].abs().max()) > 1.5


def test_the_protocol_is_theirs_1000_trials_a_5999_step_trial_no_cap_and_the_zero_start():
    cfg = compose(["rule=si_wang"])
    assert cfg.protocol.name == "trials" and cfg.protocol.max_trials == 1000
    assert cfg.protocol.balance_steps == 5999 and cfg.protocol.max_s is None
    assert cfg.plant["init_half_width"] == [0.0, 0.0, 0.0, 0.0] and cfg.plant["integrator"] == "rk4"
    assert cfg.dtype == "float64"


@pytest.mark.parametrize(
    "override, field",
    [("rule.critic_cycles=1000000000000", "rule.critic_cycles"), ("rule.alpha=2.0", "rule.alpha"),
     ("rule.redraw_history=1000000000000", "rule.redraw_history"), ("+rule.bogus=1", "rule.bogus"),
     ("rule.lr_initial=-0.3", "rule.lr_initial"), ("rule.redraw_history=101", "rule.redraw_history"),
     ("+rule.reinit_trials=1000000000000", "rule.reinit_trials"), ("rule.init_range=1000", "rule.init_range"),
     ("rule.lr_drop=11", "rule.lr_drop"), ("rule.lr_drop=-0.05", "rule.lr_drop"),
     ("rule.rescale=0", "rule.rescale"), ("rule.actor_cycles=10001", "rule.actor_cycles"),
     ("rule.lr_every=0", "rule.lr_every"), ("rule.failure_reinforcement=1e9", "rule.failure_reinforcement"),
     ("rule.lr_floor=20", "rule.lr_floor"), ("rule.redraw_count=6", "rule.redraw_count"),
     ("rule.critic_stop=-1", "rule.critic_stop"), ("learners=1000000000000", "learners")],
)  # fmt: skip
def test_every_rule_setting_is_range_checked_at_compose_with_one_line_naming_it(override, field):
    with pytest.raises(ConfigError) as info:
        compose(["rule=si_wang", override])
    assert field in str(info.value) and "\n" not in str(info.value)


def test_a_plant_with_two_actuators_is_refused_in_one_line_that_says_how_many_it_has():
    with pytest.raises(ConfigError) as info:
        make_rule(1, "plant=two_link_arm")
    assert str(info.value) == "rule=si_wang is written for one actuator; TwoLinkArm has 2 actuators"


@pytest.mark.parametrize("plant", ["cartpole", "triple_link_cartpole"])
@pytest.mark.parametrize("rule_name", ["si_wang", "grhdp"])  # GrHDP shares this protocol
def test_train_runs_the_rule_on_their_protocol(tmp_path, rule_name, plant):
    import json

    from slvsc_torch.runner import train

    cfg = compose([f"rule={rule_name}", f"plant={plant}", "learners=4", "protocol.balance_steps=20",
                   "protocol.max_trials=2", "compile=never", "log.tensorboard=false",
                   "log.progress=false"])  # fmt: skip
    metrics = train(cfg, tmp_path)
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["protocol"] == "trials" and saved["n_learners"] == 4 and saved["balance_steps"] == 20
    assert 0.0 <= metrics["success_rate"] <= 1.0 and metrics["unfinished"] == 0


@pytest.mark.parametrize("rule_name", ["si_wang", "grhdp"])
def test_rule_on_the_triple_link_is_he_ni_and_fus_setup(rule_name):
    """``rule=si_wang|grhdp plant=triple_link_cartpole`` composes conf/published/RULE_PLANT.yaml: their
    Eq. 33's Coulomb friction, the continuous voltage-driven force, their networks (critic 10-20-1 for
    GrHDP, 9-20-1 for Si and Wang's critic without s; action 8-14-1; reference 9-14-1), starts within
    +/-1 deg with the cart at rest, and 6000-step trials within 3000."""
    cfg = compose([f"rule={rule_name}", "plant=triple_link_cartpole", "learners=200", "compile=never"])
    assert (
        cfg.protocol.balance_steps == 6000 and cfg.protocol.max_trials == 3000 and cfg.protocol.max_s is None
    )
    plant = build_plant(cfg)
    assert (plant.cart_coulomb, plant.joint_coulomb, plant.tau) == (0.07, 0.003, 0.005)
    rule = build_rule(cfg, plant, build_controller(cfg, plant))
    assert rule.rule.output == "continuous" and rule.force == pytest.approx(24.7125 * 30.0)
    state = rule.init_state()
    shapes = {k: tuple(v["W1"].shape[1:]) for k, v in state["params"].items()}
    want = {"critic": (20, 9), "actor": (14, 8)}
    if rule_name == "grhdp":
        want = {"critic": (20, 10), "actor": (14, 8), "reference": (14, 9)}
    assert shapes == want
    x = state["x"]
    assert (x[:, [0, 4]] == 0).all() and (x[:, 1:4].abs() <= math.radians(1.0)).all()
    assert x[:, 1:4].std() > math.radians(0.4)  # drawn, not the zero state


@pytest.mark.slow  # compiles its own graph (a minute or two on 2 cores)
@pytest.mark.parametrize("rule_name", ["si_wang", "grhdp"])  # GrHDP shares inner_cycles
def test_the_compiled_step_is_the_eager_step(rule_name):
    """The inner cycles are ``while_loop``s when compiled: 200 steps of 8 learners give the eager
    step's failures, redraws and trial lengths, and its weights to round-off."""
    from slvsc_torch.build import build_trainer

    cfg = compose([f"rule={rule_name}", "learners=8", "seed=3"])
    plant = build_plant(cfg)
    eager, compiled = (
        build_trainer(cfg, plant, build_controller(cfg, plant), compile=c) for c in (False, True)
    )
    for t in (eager, compiled):
        for _ in range(4):
            t.learn_steps(50)
    assert int(eager.state["failures"].sum()) > 0
    for key in ("failures", "reinits", "trial_steps", "history"):
        assert torch.equal(compiled.state[key], eager.state[key]), key
    for kind, params in eager.state["params"].items():
        for name, w in params.items():
            torch.testing.assert_close(compiled.state["params"][kind][name], w, rtol=1e-9, atol=1e-10)


@pytest.mark.parametrize("rule_name", ["si_wang", "grhdp"])
def test_the_noise_level_is_read_from_the_state_so_one_compiled_graph_serves_every_level(rule_name):
    """A saved compiled step is shared by configs that differ only in a noise level (``graph_key``
    keeps which noise is on, not how much), so the step must read the level from its state: the
    rule built for 5% actuator noise, stepped from the state of the rule built for 20%, gives the 20%
    rule's step, and the 5% rule's own state a different one."""

    def rule(level):
        cfg = compose([f"rule={rule_name}", "learners=6", "seed=4", "compile=never",
                       f"noise.actuator_uniform={level}", f"noise.sensor_uniform={level}"])  # fmt: skip
        plant = build_plant(cfg)
        return build_rule(cfg, plant, build_controller(cfg, plant))

    low, high = rule(0.05), rule(0.2)
    state = high.init_state()
    state["x"] = state["x"] + 0.01  # off the zero state, so that the sensors' noise reads something
    a, rec_a = low.step(state)
    b, rec_b = high.step(state)
    torch.testing.assert_close(rec_a["x"], rec_b["x"], rtol=0, atol=0)
    for kind in b["params"]:
        for name, w in b["params"][kind].items():
            torch.testing.assert_close(a["params"][kind][name], w, rtol=0, atol=0)
    _, rec_low = low.step({**low.init_state(), "x": state["x"]})
    assert not torch.equal(rec_low["x"], rec_b["x"])
