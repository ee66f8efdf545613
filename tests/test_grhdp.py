"""``rule=grhdp``: He, Ni and Fu's (2012) goal representation HDP, as their paper gives it.

An oracle (one sampling step written out in numpy from their equations, beside the library's step),
and tests that each published detail is what the step does, so that flipping one fails a test: the
reference network trained at the failing step, the stepwise step sizes to 0.001 for all three
networks, the caps N_c, N_a, N_r and thresholds T_c, T_a, T_r, binary r, their starts and protocol.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from slvsc_torch import noise
from slvsc_torch.build import build_controller, build_plant, build_rule, build_trainer, compose
from slvsc_torch.errors import ConfigError
from slvsc_torch.learning import grhdp
from slvsc_torch.learning.grhdp import GrHDPSettings
from slvsc_torch.learning.si_wang import fresh_starts, stepwise_rate
from tests.test_si_wang_rule import NF, bsig, rk4

ALPHA, MAG = 0.95, 10.0
PUBLISHED = {"Nc": 80, "Na": 100, "Nr": 50, "Tc": 0.05, "Ta": 0.005, "Tr": 0.05}


def step_size(lfts):
    """Their schedule, iterated from the trial's start: 0.3, -0.05 every 5 steps, 0.001 once below 0.01."""
    lr = 0.3
    for k in range(1, lfts + 1):
        if k % 5 == 0:
            lr -= 0.05
        lr = 0.001 if lr < 0.01 else lr
    return lr


def oracle_step(wc1, wc2, wa1, wa2, wr1, wr2, state, Jprev, lfts, Nc=80, Na=100, Nr=50, Tc=0.05, Ta=0.005,
                Tr=0.05, continuous=False, sensed=None, gain=1.0):  # fmt: skip
    """One sampling step of one learner from the paper's equations: ``wc1`` (6 inputs [z, s, v], 6),
    ``wc2`` (6,), ``wa1`` (4, 6), ``wa2`` (6,), ``wr1`` (5 inputs [z, v], 6), ``wr2`` (6,);
    ``continuous``: the force ``MAG v`` (their triple link's voltage), not ``MAG sign(v)``. With noise,
    ``sensed = (y, read)``: the reading the step acts on and the function that reads the next state;
    ``gain``: the actuator's factor on the force."""
    wc1, wc2, wa1, wa2, wr1, wr2 = (w.copy() for w in (wc1, wc2, wa1, wa2, wr1, wr2))
    hid = wc2.size
    y, read = sensed if sensed is not None else (state, lambda x: x)
    inputs = y / NF
    v = bsig(bsig(inputs @ wa1) @ wa2)
    newSt = rk4(state, gain * (MAG * v if continuous else MAG * (1.0 if v >= 0 else -1.0)))
    inputs = read(newSt) / NF

    def reference(v):
        h = bsig(np.append(inputs, v) @ wr1)
        return h, bsig(h @ wr2)

    def critic(s, v):
        p = bsig(np.concatenate([inputs, [s, v]]) @ wc1)
        return p, p @ wc2

    g = bsig(inputs @ wa1)
    v = bsig(g @ wa2)
    h, s = reference(v)
    p, J = critic(s, v)
    failure = abs(newSt[0]) > math.radians(12.0) or abs(newSt[1]) > 2.4
    r = -1.0 if failure else 0.0
    lr = step_size(lfts)
    cycles = []
    # reference network, path 2: e_f = alpha J(t) - [J(t-1) - r(t)], through dJ/ds
    cyc, e = 0, ALPHA * J - (Jprev - r)
    while 0.5 * e**2 > Tr and cyc < Nr:
        dJds = sum(wc2[i] * 0.5 * (1 - p[i] ** 2) * wc1[4, i] for i in range(hid))
        dsdq = 0.5 * (1 - s**2)
        for j in range(wr2.size):
            wr1[:, j] -= lr * ALPHA * e * dJds * dsdq * wr2[j] * 0.5 * (1 - h[j] ** 2) * np.append(inputs, v)
        wr2 = wr2 - lr * ALPHA * e * dJds * dsdq * h
        h, s = reference(v)
        p, J = critic(s, v)
        cyc, e = cyc + 1, ALPHA * J - (Jprev - r)
    cycles.append(cyc)
    # critic, path 3: e_c = alpha J(t) - [J(t-1) - s(t)]
    cyc, e = 0, ALPHA * J - (Jprev - s)
    while 0.5 * e**2 > Tc and cyc < Nc:
        for i in range(hid):
            wc1[:, i] -= lr * ALPHA * e * wc2[i] * 0.5 * (1 - p[i] ** 2) * np.concatenate([inputs, [s, v]])
        wc2 = wc2 - lr * ALPHA * e * p
        p, J = critic(s, v)
        cyc, e = cyc + 1, ALPHA * J - (Jprev - s)
    cycles.append(cyc)
    # action network, path 1: e_a = J(t) - U_c, U_c = 0, through the critic's u input
    cyc = 0
    while Ta < 0.5 * J**2 and cyc < Na:
        dJdv = sum(wc2[i] * 0.5 * (1 - p[i] ** 2) * wc1[5, i] for i in range(hid))
        dvdq = 0.5 * (1 - v**2)
        for j in range(wa2.size):
            wa1[:, j] -= lr * J * dJdv * dvdq * wa2[j] * 0.5 * (1 - g[j] ** 2) * inputs
        wa2 = wa2 - lr * J * dJdv * dvdq * g
        g = bsig(inputs @ wa1)
        v = bsig(g @ wa2)
        p, J = critic(s, v)
        cyc += 1
    cycles.append(cyc)
    return {"wc1": wc1, "wc2": wc2, "wa1": wa1, "wa2": wa2, "wr1": wr1, "wr2": wr2, "x": newSt, "J": J,
            "s": s, "v": v, "failure": failure, "cycles": cycles}  # fmt: skip


def make_rule(n, *overrides):
    cfg = compose(["rule=grhdp", f"learners={n}", "compile=never", *overrides])
    plant = build_plant(cfg)
    rule = build_rule(cfg, plant, build_controller(cfg, plant))
    rule.eager = True
    return rule


# (theta, y, theta', y'), J_prev and the step within the trial (lfts) of five learners: one about to
# fail, three mid-trial at different points of the schedule, one past its floor
CASES = [
    ([0.20, 0.3, 0.6, 0.1], 0.4, 3),
    ([0.02, -0.5, -0.3, 0.4], -0.8, 7),
    ([-0.05, 1.0, 0.2, -0.7], 0.9, 25),
    ([0.01, 0.0, 0.1, 0.0], -0.3, 30),
    ([-0.03, 0.2, -0.4, 0.3], 0.6, 31),
]


def weights(n, seed=7, scale=1.0):
    rs = np.random.default_rng(seed)
    return {
        "critic": {"W1": rs.uniform(-1, 1, (n, 6, 6)) * scale, "w2": rs.uniform(-1, 1, (n, 6)) * scale},
        "actor": {"W1": rs.uniform(-1, 1, (n, 6, 4)), "w2": rs.uniform(-1, 1, (n, 1, 6))},
        "reference": {"W1": rs.uniform(-1, 1, (n, 6, 5)), "w2": rs.uniform(-1, 1, (n, 1, 6))},
    }


def run_cases(rule, W, cases, step=0):
    """One step of ``rule`` from the ``cases``' states with the weights ``W``, ``step`` steps into the run."""
    state = rule.init_state()
    state["step"] = torch.tensor(step)
    state["params"] = {k: {name: torch.from_numpy(w) for name, w in v.items()} for k, v in W.items()}
    state["x"] = torch.tensor([c[0] for c in cases], dtype=torch.float64)
    state["J_prev"] = torch.tensor([c[1] for c in cases], dtype=torch.float64)
    state["trial_steps"] = torch.tensor([c[2] - 1 for c in cases])
    return rule.step(state)


def oracle_weights(W, i):
    """Learner ``i``'s weights of ``W`` (the library's layout) as the oracle names and lays them out."""
    c, a, r = W["critic"], W["actor"], W["reference"]
    return {"wc1": c["W1"][i].T, "wc2": c["w2"][i], "wa1": a["W1"][i].T, "wa2": a["w2"][i, 0],
            "wr1": r["W1"][i].T, "wr2": r["w2"][i, 0]}  # fmt: skip


def oracle_of(W, i, case, **kw):
    x, J_prev, lfts = case
    return oracle_step(**oracle_weights(W, i), state=np.array(x), Jprev=J_prev, lfts=lfts, **kw)


def assert_matches(new, rec, want, i):
    got = new["params"]
    tol = {"rtol": 1e-9, "atol": 1e-12}
    np.testing.assert_allclose(got["reference"]["W1"][i].numpy().T, want["wr1"], **tol)
    np.testing.assert_allclose(got["reference"]["w2"][i, 0].numpy(), want["wr2"], **tol)
    np.testing.assert_allclose(got["critic"]["W1"][i].numpy().T, want["wc1"], **tol)
    np.testing.assert_allclose(got["critic"]["w2"][i].numpy(), want["wc2"], **tol)
    np.testing.assert_allclose(got["actor"]["W1"][i].numpy().T, want["wa1"], **tol)
    np.testing.assert_allclose(got["actor"]["w2"][i, 0].numpy(), want["wa2"], **tol)
    np.testing.assert_allclose(rec["x"][i].numpy(), want["x"], rtol=1e-12, atol=1e-14)
    assert bool(rec["failed"][i]) == want["failure"]
    assert float(rec["v"][i]) == pytest.approx(want["v"], rel=1e-9, abs=1e-12)
    assert float(rec["s"][i, 0]) == pytest.approx(want["s"], rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("output", ["sign", "continuous"])
@pytest.mark.parametrize("scale", [1.0, 2.5])  # 2.5: a critic far from its targets (more cycles)
def test_one_step_of_the_rule_is_the_papers_equations_computed_by_hand(scale, output):
    W = weights(len(CASES), scale=scale)
    rule = make_rule(len(CASES), f"rule.output={output}")
    new, rec = run_cases(rule, W, CASES)
    seen_failure, seen = False, [0, 0, 0]
    for i, case in enumerate(CASES):
        want = oracle_of(W, i, case, continuous=output == "continuous")
        assert_matches(new, rec, want, i)
        if want["failure"]:
            seen_failure = True
            assert int(new["trial_steps"][i]) == 0
            assert want["cycles"][0] > 0  # the reference network learned at the failing step
        else:
            assert float(new["J_prev"][i]) == pytest.approx(want["J"], rel=1e-9, abs=1e-12)
            np.testing.assert_allclose(new["x"][i].numpy(), want["x"], rtol=1e-12)
            assert int(new["trial_steps"][i]) == case[2]
        seen = [a + b for a, b in zip(seen, want["cycles"], strict=True)]
    assert seen_failure and min(seen) > 0  # the cases reach a failure and all three inner loops


def test_with_noise_the_networks_read_the_sensors_and_the_plant_gets_the_noisy_force():
    """Sensors and actuator at 10%, 40 steps into the run: the step acts on the reading of ``x`` at
    its own counter, learns from the reading of the next state at the next counter, and the plant
    steps with ``F sign(v) (1 + e)``; the draws are ``slvsc_torch.noise``'s (tested on their own).
    The trial's step counts 4 and 9 sit on the schedule's steps, and the run's step counter moves on
    by one."""
    cases = [(c[0], c[1], lfts) for c, lfts in zip(CASES, [4, 9, 25, 30, 31], strict=True)]
    W = weights(len(cases))
    rule = make_rule(len(cases), "noise.sensor_uniform=0.1", "noise.actuator_uniform=0.1", "seed=3")
    step = 40
    x = torch.tensor([c[0] for c in cases], dtype=torch.float64)  # the states stepped from
    new, rec = run_cases(rule, W, cases, step)
    level = {"sensor_uniform": 0.1, "actuator_uniform": 0.1}
    seed, ids = torch.tensor(3), torch.arange(len(cases))

    def at(counter):
        return torch.full_like(ids, counter)

    y = noise.measure(x, level, seed, ids, at(step)).numpy()
    gain = noise.actuate(torch.ones(len(cases), 1, dtype=torch.float64), level, seed, ids, at(step))
    assert not np.allclose(y, x.numpy()) and not torch.allclose(gain, torch.ones_like(gain))
    for i, case in enumerate(cases):

        def read(x, i=i):
            x = torch.as_tensor(x, dtype=torch.float64).expand(len(cases), -1)
            return noise.measure(x, level, seed, ids, at(step + 1))[i].numpy()

        want = oracle_of(W, i, case, sensed=(y[i], read), gain=float(gain[i, 0]))
        assert_matches(new, rec, want, i)
        if want["failure"]:  # the next trial's J(t-1): the new weights at the reading of its start
            drawn = fresh_starts(rule.init_half_width, seed, torch.tensor(step + 1), ids, torch.float64)
            assert torch.equal(new["x"][i], drawn[i])  # a restart drawn in the run's dtype
            start = read(new["x"][i].numpy())
            assert float(new["J_prev"][i]) == pytest.approx(value_of(want, start), rel=1e-9, abs=1e-12)
    assert bool(rec["failed"].any())
    assert int(new["step"]) == step + 1
    assert {"J", "e_c", "e_a", "e_f"} <= set(rec)


def value_of(w, x):
    """``J`` of the three networks ``w`` (the oracle's weights) at the state ``x``, in numpy."""
    z = x / NF
    v = bsig(bsig(z @ w["wa1"]) @ w["wa2"])
    s = bsig(bsig(np.append(z, v) @ w["wr1"]) @ w["wr2"])
    return bsig(np.concatenate([z, [s, v]]) @ w["wc1"]) @ w["wc2"]


def test_a_run_starts_from_j_at_the_sensors_reading_of_its_start():
    """With sensor noise, the first ``J(t-1)`` is the three networks' ``J`` at the reading of the
    start, drawn at counter 0, not at the true start."""
    rule = make_rule(4, "noise.sensor_uniform=0.1", "seed=5")
    state = rule.init_state()
    level = {"sensor_uniform": 0.1}
    ids = torch.arange(4)
    y = noise.measure(state["x"], level, torch.tensor(5), ids, torch.zeros_like(ids)).numpy()
    P = {k: {n: w.numpy() for n, w in v.items()} for k, v in state["params"].items()}
    for i in range(4):
        w = oracle_weights(P, i)
        assert float(state["J_prev"][i]) == pytest.approx(value_of(w, y[i]), rel=1e-9, abs=1e-12)
        assert value_of(w, y[i]) != pytest.approx(value_of(w, state["x"][i].numpy()), rel=1e-9, abs=1e-12)


def test_a_learner_whose_next_state_is_not_finite_keeps_its_state_and_the_others_move_on():
    """The plant's step gives learner 0 a non-finite state: that learner's next state is its last one,
    and learner 1 steps as it would alone."""
    rule = make_rule(2)
    state = rule.init_state()
    state["x"] = torch.tensor([[0.01, 0.0, math.inf, 0.0], [0.01, 0.0, 0.1, 0.0]], dtype=torch.float64)
    _, rec = rule.step(state)
    alone = make_rule(1)
    one = alone.init_state()
    one["x"], one["params"] = (
        state["x"][1:],
        {k: {n: w[1:] for n, w in v.items()} for k, v in state["params"].items()},
    )
    _, rec1 = alone.step(one)
    assert torch.equal(rec["x"][0], state["x"][0])
    assert torch.equal(rec["x"][1], rec1["x"][0]) and not torch.equal(rec1["x"][0], state["x"][1])


def test_a_step_with_learning_off_changes_no_weight_even_where_a_redraw_is_due():
    """``learn=False`` (the learning-off baseline): a failing learner whose last trials are stuck keeps
    all three networks, though ``rule.redraw_count=5`` would redraw them while learning."""
    rule = make_rule(2, "rule.redraw_count=5")
    state = rule.init_state()
    state["x"] = torch.tensor(
        [[0.5, 0.0, 0.0, 0.0], [0.5, 0.0, 0.0, 0.0]], dtype=torch.float64
    )  # past 12 deg
    state["history"] = torch.full_like(state["history"], 9)
    state["trial_steps"] = torch.full_like(state["trial_steps"], 8)
    frozen, rec = rule.step(state, learn=False)
    learned, _ = rule.step(state)
    assert bool(rec["failed"].all())
    for kind in ("critic", "actor", "reference"):
        for name, w in state["params"][kind].items():
            assert torch.equal(frozen["params"][kind][name], w)
    assert bool((learned["reinits"] > state["reinits"]).all())  # learning, the redraw was due


@pytest.mark.parametrize(
    ("field", "lo", "hi"),
    [("lr_every", 1, 10**6), ("critic_cycles", 0, 10**4), ("actor_cycles", 0, 10**4),
     ("reference_cycles", 0, 10**4), ("reference_hidden", 1, 1000), ("redraw_history", 2, 100),
     ("redraw_diff", 0, 10**9), ("redraw_count", 0, 99)],
)  # fmt: skip
def test_each_count_takes_the_ends_of_its_range_and_refuses_one_past_them(field, lo, hi):
    """Both ends of each count's range allowed, one beyond each refused, in a line that names
    ``rule.<field>``; ``redraw_count`` at most the 99 adjacent pairs of the longest history (100)."""
    beside = {"redraw_history": 100} if field == "redraw_count" else {}
    for ok in (lo, hi):
        GrHDPSettings(**{field: ok, **beside}).check()
    for bad in (lo - 1, hi + 1):
        with pytest.raises(ConfigError, match=f"rule.{field}"):
            GrHDPSettings(**{field: bad, **beside}).check()


def test_the_caps_count_cycles_and_the_thresholds_end_them():
    """With thresholds no error meets, each loop runs exactly N cycles (N_r, N_c, N_a = 4, 3, 2 here);
    with the published ones, some loops end early: both as the oracle."""
    W = weights(len(CASES), seed=11, scale=2.0)
    caps = {"Nr": 4, "Nc": 3, "Na": 2, "Tr": 1e-30, "Tc": 1e-30, "Ta": 1e-30}
    rule = make_rule(len(CASES), "rule.reference_cycles=4", "rule.critic_cycles=3", "rule.actor_cycles=2",
                     "rule.reference_stop=1e-30", "rule.critic_stop=1e-30",
                     "rule.actor_stop=1e-30")  # fmt: skip
    new, rec = run_cases(rule, W, CASES)
    for i, case in enumerate(CASES):
        want = oracle_of(W, i, case, **caps)
        assert want["cycles"] == [4, 3, 2]
        assert_matches(new, rec, want, i)


def test_the_reference_network_learns_at_the_failing_step_from_r_minus_one():
    """At a failure r = -1 is the one signal a binary reinforcement gives: the reference network's
    cycles run there (e_f = alpha J - [J(t-1) + 1]), before the restart."""
    W = weights(1, seed=3)
    rule = make_rule(1)
    case = ([0.2094, 0.0, 2.0, 0.0], 2.0, 12)
    new, rec = run_cases(rule, W, [case])
    want = oracle_of(W, 0, case)
    assert want["failure"] and bool(rec["failed"][0]) and want["cycles"][0] > 0
    assert_matches(new, rec, want, 0)
    assert not np.allclose(new["params"]["reference"]["W1"][0].numpy(), W["reference"]["W1"][0])
    assert float(rec["U"][0]) == 1.0  # -r: the record's cost
    # a step that does not fail has r = 0 in the reference network's error
    quiet = ([0.0, 0.0, 0.0, 0.0], 0.0, 12)
    _, rec = run_cases(make_rule(1), W, [quiet])
    assert not bool(rec["failed"][0]) and float(rec["U"][0]) == 0.0


def test_the_step_sizes_fall_stepwise_from_0_3_by_0_05_every_5_steps_to_0_001():
    k = torch.arange(1, 41)
    lr = stepwise_rate(k, GrHDPSettings()).numpy()
    want = [0.3] * 4 + [0.25] * 5 + [0.2] * 5 + [0.15] * 5 + [0.1] * 5 + [0.05] * 5 + [0.001] * 11
    np.testing.assert_allclose(lr, want, atol=1e-12)
    assert [step_size(int(i)) for i in k] == pytest.approx(want, abs=1e-12)


def test_the_settings_are_the_published_ones():
    s = GrHDPSettings()
    assert (s.critic_cycles, s.actor_cycles, s.reference_cycles) == (80, 100, 50)
    assert (s.critic_stop, s.actor_stop, s.reference_stop) == (0.05, 0.005, 0.05)
    assert (s.lr_initial, s.lr_drop, s.lr_every, s.lr_floor) == (0.3, 0.05, 5, 0.001)
    assert (s.alpha, s.failure_reinforcement) == (0.95, -1.0)
    rule = make_rule(1)
    assert rule.rule == s  # conf/rule/grhdp.yaml gives the same values


def test_the_protocol_and_the_starts_are_theirs():
    cfg = compose(["rule=grhdp"])
    assert cfg.protocol.name == "trials" and cfg.protocol.max_trials == 1000
    assert cfg.protocol.balance_steps == 6000 and cfg.protocol.max_s is None
    assert cfg.plant["integrator"] == "rk4" and cfg.dtype == "float64"
    half = cfg.plant["init_half_width"]
    assert half == pytest.approx([math.radians(0.1), 0.0, math.radians(0.5), 0.0])
    rule = make_rule(200)
    state = rule.init_state()
    x = state["x"]
    assert (x[:, 0].abs() <= math.radians(0.1)).all() and (x[:, 2].abs() <= math.radians(0.5)).all()
    assert (x[:, [1, 3]] == 0).all() and x[:, 0].std() > math.radians(0.04)
    # a restart draws a fresh start in the same band
    state["x"] = torch.tensor([[0.2094, 0.0, 2.0, 0.0]] * 200, dtype=torch.float64)
    new, rec = rule.step(state)
    assert rec["failed"].all()
    assert (new["x"][:, 0].abs() <= math.radians(0.1)).all() and not torch.equal(new["x"], x)
    assert (new["trial_steps"] == 0).all() and (new["failures"] == 1).all()


def test_the_three_networks_are_bipolar_without_biases_and_the_critic_sees_s_and_the_continuous_v():
    rule = make_rule(3)
    state = rule.init_state()
    shapes = {k: {n: tuple(w.shape) for n, w in v.items()} for k, v in state["params"].items()}
    assert shapes == {"critic": {"W1": (3, 6, 6), "w2": (3, 6)}, "actor": {"W1": (3, 6, 4), "w2": (3, 1, 6)},
                      "reference": {"W1": (3, 6, 5), "w2": (3, 1, 6)}}  # fmt: skip
    w = torch.cat([t.flatten() for m in state["params"].values() for t in m.values()])
    assert w.abs().max() <= 1.0 and w.min() < -0.9 and w.max() > 0.9  # uniform in [-1, 1]
    new, rec = rule.step(state, learn=False)
    v, s = rec["v"], rec["s"][:, 0]
    assert ((v.abs() > 0) & (v.abs() < 1)).all() and ((s.abs() > 0) & (s.abs() < 1)).all()
    z = rec["x"] / rule.divisor
    J, _ = grhdp.grhdp_critic_forward(state["params"]["critic"], z, s.unsqueeze(-1), v.unsqueeze(-1))
    assert torch.allclose(rec["J"], J)
    v0, _ = grhdp.actor_forward(state["params"]["actor"], state["x"] / rule.divisor)
    assert torch.equal(rec["u"][:, 0], torch.where(v0[:, 0] >= 0, 10.0, -10.0).double())
    for kind in state["params"]:  # learning off: no network moves
        for name, w in state["params"][kind].items():
            assert torch.equal(new["params"][kind][name], w)


@pytest.mark.parametrize("count", [0, 5])
def test_the_redraw_of_si_and_wangs_code_is_off_unless_asked_and_then_draws_all_three_networks(count):
    rule = make_rule(2, f"rule.redraw_count={count}")
    state = rule.init_state()
    state["x"] = torch.tensor([[0.2094, 0.0, 2.0, 0.0], [0.0, 0.0, 0.0, 0.0]], dtype=torch.float64)
    state["history"] = torch.tensor([[1, 2, 3, 4, 5, 6], [1, 2, 3, 4, 5, 6]])
    state["trial_steps"] = torch.tensor([6, 6])
    new, rec = rule.step(state)
    assert rec["failed"].tolist() == [True, False]
    assert new["history"].tolist() == [[2, 3, 4, 5, 6, 7], [1, 2, 3, 4, 5, 6]]
    assert new["reinits"].tolist() == ([1, 0] if count else [0, 0])
    second = torch.ones(2, dtype=torch.long)
    for kind, stream in (("critic", grhdp.STREAM_CRITIC), ("actor", grhdp.STREAM_ACTOR),
                         ("reference", grhdp.STREAM_REFERENCE)):  # fmt: skip
        fresh = grhdp.uniform_weights(state["seed"], state["ids"], second, state["params"][kind], stream, 1.0)
        for name, w in new["params"][kind].items():
            assert torch.equal(w[0], fresh[name][0]) == bool(count) and not torch.equal(w[1], fresh[name][1])


def test_learners_stepped_in_blocks_are_the_learners_stepped_together():
    cfg = compose(["rule=grhdp", "learners=6", "seed=2", "compile=never"])
    plant = build_plant(cfg)
    whole = build_trainer(cfg, plant, build_controller(cfg, plant))
    blocks = build_trainer(cfg, plant, build_controller(cfg, plant))
    blocks.block = 4
    for t in (whole, blocks):
        for _ in range(3):
            t.learn_steps(20)
    assert int(whole.state["failures"].sum()) > 0
    for key in ("x", "failures", "trial_steps", "J_prev"):
        assert torch.equal(whole.state[key], blocks.state[key]), key
    for kind, params in whole.state["params"].items():
        for name, w in params.items():
            assert torch.equal(blocks.state["params"][kind][name], w)


@pytest.mark.parametrize(
    "override, field",
    [("rule.critic_cycles=1000000000000", "rule.critic_cycles"), ("rule.alpha=0", "rule.alpha"),
     ("rule.reference_cycles=10001", "rule.reference_cycles"), ("+rule.bogus=1", "rule.bogus"),
     ("rule.reference_stop=0", "rule.reference_stop"), ("rule.reference_hidden=0", "rule.reference_hidden"),
     ("rule.reference_hidden=1000000000000", "rule.reference_hidden"), ("rule.lr_floor=-1", "rule.lr_floor"),
     ("rule.lr_initial=11", "rule.lr_initial"), ("rule.init_range=1000", "rule.init_range"),
     ("rule.actor_cycles=1.5", "rule.actor_cycles"), ("+rule.reference={}", "rule.reference"),
     ("+rule.lr_reference=0.03", "rule.lr_reference"), ("learners=1000000000000", "learners")],
)  # fmt: skip
def test_every_rule_setting_is_range_checked_at_compose_with_one_line_naming_it(override, field):
    with pytest.raises(ConfigError) as info:
        compose(["rule=grhdp", override])
    assert field in str(info.value) and "\n" not in str(info.value)


def test_the_rule_refuses_a_plant_with_more_than_one_actuator_and_an_unknown_field_by_name():
    scales = ["critic.model.scale=[1.0,1.0,1.0,1.0,1.0]", "actor.model.scale=[1.0,1.0,1.0,1.0]"]
    with pytest.raises(
        ConfigError, match="^rule=grhdp is written for one actuator; TwoLinkArm has 2 actuators$"
    ):
        make_rule(1, "plant=two_link_arm", *scales)  # two torques
    with pytest.raises(ConfigError, match=r"rule\.bogus'; rule=grhdp takes"):
        compose(["rule=grhdp", "+rule.bogus=1"])


def test_the_rule_refuses_models_that_are_not_its_networks():
    with pytest.raises(ConfigError, match=r"SiWangActor \(conf/rule/grhdp\.yaml selects them\)"):
        make_rule(1, "actor=mlp")
    with pytest.raises(
        ConfigError, match=r"takes one input scaling: .* \(got \[1\.0, 1\.0, 1\.0, 1\.0, 1\.0\] and"
    ):
        make_rule(1, "critic.model.scale=[1.0,1.0,1.0,1.0,1.0]")
