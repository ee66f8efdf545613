"""Si and Wang's (2001) networks (``critic=si_wang``, ``actor=si_wang``) computed by hand; their rule,
``rule=si_wang``, is tests/test_si_wang_rule.py's."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from slvsc_torch.control import ACTORS, CRITICS, OutputMap, SelfLearningController
from slvsc_torch.control.actor import SiWangActor
from slvsc_torch.control.critic import SiWangCritic

SCALE = [math.radians(12.0), 2.4, math.radians(120.0), 1.5]  # the cart-pole's order: theta, y, theta', y'


def bsig(q: np.ndarray) -> np.ndarray:
    """The bipolar sigmoid as Si and Wang write it."""
    return (1.0 - np.exp(-q)) / (1.0 + np.exp(-q))


def weights(shape, seed):
    return np.random.default_rng(seed).uniform(-1.0, 1.0, shape)


def test_the_models_are_registered_and_see_the_raw_state():
    assert CRITICS["si_wang"] is SiWangCritic and ACTORS["si_wang"] is SiWangActor
    assert SiWangCritic.obs == "x" and SiWangActor.obs == "x"


def test_the_critic_is_a_5_6_1_bipolar_sigmoid_network_on_the_scaled_state_and_action():
    n, batch = 2, 3
    c = SiWangCritic(n, state_dim=4, scale=SCALE).double()
    assert c.W1.shape == (n, 6, 5) and c.w2.shape == (n, 6)
    assert sorted(name for name, _ in c.named_parameters()) == ["W1", "w2"]  # no biases
    W1, w2 = weights((n, 6, 5), 0), weights((n, 6), 1)
    with torch.no_grad():
        c.W1.copy_(torch.from_numpy(W1))
        c.w2.copy_(torch.from_numpy(w2))
    x = np.random.default_rng(2).normal(0.0, 0.3, (n, batch, 4))
    u = np.where(np.random.default_rng(3).random((n, batch, 1)) < 0.5, -1.0, 1.0)
    J = c(torch.from_numpy(x), torch.from_numpy(u)).detach().numpy()
    assert J.shape == (n, batch)
    for i in range(n):
        for b in range(batch):
            inputs = np.concatenate((x[i, b] / np.array(SCALE), u[i, b]))
            want = sum(w2[i, h] * bsig(W1[i, h] @ inputs) for h in range(6))
            assert J[i, b] == pytest.approx(want, rel=1e-12, abs=1e-14)


def test_the_actor_is_a_4_6_1_bipolar_sigmoid_network_with_a_bipolar_output():
    n, batch = 2, 3
    a = SiWangActor(n, state_dim=4, scale=SCALE).double()
    assert a.W1.shape == (n, 6, 4) and a.w2.shape == (n, 1, 6)
    assert sorted(name for name, _ in a.named_parameters()) == ["W1", "w2"]
    W1, w2 = weights((n, 6, 4), 4), weights((n, 1, 6), 5)
    with torch.no_grad():
        a.W1.copy_(torch.from_numpy(W1))
        a.w2.copy_(torch.from_numpy(w2))
    x = np.random.default_rng(6).normal(0.0, 0.3, (n, batch, 4))
    v = a(torch.from_numpy(x)).detach().numpy()
    assert v.shape == (n, batch, 1) and (np.abs(v) < 1).all()
    for i in range(n):
        for b in range(batch):
            hidden = bsig(W1[i] @ (x[i, b] / np.array(SCALE)))
            assert v[i, b, 0] == pytest.approx(bsig(w2[i, 0] @ hidden), rel=1e-12, abs=1e-14)


def test_the_controller_feeds_them_the_raw_state_and_u_over_F_and_applies_plus_or_minus_F():
    c, a = SiWangCritic(1, 4, scale=SCALE), SiWangActor(1, 4, scale=SCALE)
    c.init_parameters(0, torch.arange(1), 100, 0.5)
    a.init_parameters(0, torch.arange(1), 200, 0.5)
    ctrl = SelfLearningController(c, a, OutputMap(10.0, gradient="identity"), 10.0, [1e9, 1e9]).double()
    x = 0.1 * torch.randn(1, 5, 4, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    u = ctrl.act(x)
    assert set(u.unique().tolist()) <= {-10.0, 10.0}
    assert torch.equal(u, torch.where(a(x) >= 0, 10.0, -10.0))
    torch.testing.assert_close(ctrl.J(x, u), c(x, u / 10.0), rtol=0, atol=0)


def test_a_scale_of_the_wrong_length_or_sign_is_refused():
    with pytest.raises(ValueError, match="scale"):
        SiWangCritic(1, 4, scale=[1.0, 2.0])
    with pytest.raises(ValueError, match="scale"):
        SiWangActor(1, 4, scale=[1.0, 0.0, 1.0, 1.0])


# --- the inputs' scale on a plant (scale: null) -----------------------------------------------------
def test_the_cart_pole_runs_on_their_scale_and_the_spec_rule_gives_it_within_5_percent():
    """Si and Wang's scale is published for the cart-pole alone; the rule that fills ``scale: null``
    on other plants (failure limits, and each rate as 0.15 s of full force gives it) is held to it."""
    from slvsc_torch.build import build_controller, compose
    from slvsc_torch.control.surface import input_scale_from_spec
    from slvsc_torch.plants import CartPole

    for rule in ("si_wang", "grhdp"):
        ctrl = build_controller(compose([f"rule={rule}"]), n_learners=1)
        assert ctrl.actor.divisor.tolist() == SCALE
        assert ctrl.critic.divisor.tolist() == SCALE + [1.0] * (rule == "grhdp")  # s unscaled
    plant = CartPole()
    plant.input_scale = None  # as a plant without a published scale
    derived = input_scale_from_spec(plant)
    assert derived[:2] == SCALE[:2]  # the failure limits, 12 deg and 2.4 m
    # by hand: 10 N on the Barto cart-pole at rest moves the pole at 14.63 rad/s^2, the cart at 9.76
    # m/s^2; 0.15 s of it gives 2.195 rad/s and 1.463 m/s against their 120 deg/s and 1.5 m/s
    np.testing.assert_allclose(derived[2:], [0.15 * 14.634, 0.15 * 9.756], rtol=1e-3)
    assert all(abs(d / s - 1.0) < 0.05 for d, s in zip(derived, SCALE, strict=True))


def test_on_a_plant_without_a_published_scale_each_rate_is_the_full_inputs_in_0_15_s(monkeypatch):
    """The ball on a beam: the torque does not move the ball in one step, so the ball's rate takes the
    beam's ratio of rate to limit; the rest as the rule says (docs/literature.md)."""
    from pathlib import Path

    from slvsc_torch.build import build_controller, compose

    suite = Path(__file__).resolve().parents[1] / "scripts" / "suite"
    monkeypatch.syspath_prepend(str(suite))  # as tests/test_suite_plants.py selects the suite's plants
    cfg = compose([f"hydra.searchpath=[file://{suite / 'conf'}]", "plant=ball_beam", "rule=si_wang"])
    d = build_controller(cfg, n_learners=1).actor.divisor.tolist()
    # limits 0.5 m (ball) and 0.5 rad (beam); 1 N m turns the beam at 20 rad/s^2: 3.0 rad/s in 0.15 s
    np.testing.assert_allclose(d, [0.5, 0.5, 3.0, 3.0], rtol=1e-3)


def test_a_plant_coordinate_without_a_failure_limit_is_refused_in_one_line_naming_the_scale():
    from slvsc_torch.build import compose
    from slvsc_torch.errors import ConfigError

    with pytest.raises(ConfigError) as info:
        compose(["rule=si_wang", "plant=acrobot", "+plant.failure_limits=[0.5,null,null,null]"])
    msg = str(info.value)
    assert msg.startswith("critic.model.scale=null needs a failure limit") and "\n" not in msg
    assert msg.endswith("'theta2' has none: set the model's scale (one divisor per state)")


def test_a_slow_coordinate_keeps_its_own_rate_and_a_plant_that_no_input_moves_is_refused():
    from slvsc_torch.control.surface import input_scale_from_spec
    from slvsc_torch.plants import CartPole

    # by hand, the Barto cart-pole at rest with a 20-kg cart: M = 20.1 kg, theta'' = -(F / M) / (l (4/3
    # - m / M)) = -0.74905 rad/s^2 and y'' = (F - m l theta'') / M = 0.49938 m/s^2 for F = 10 N: both
    # below 1, each still its own rate
    heavy = CartPole(m_c=20.0)
    heavy.input_scale = None
    np.testing.assert_allclose(input_scale_from_spec(heavy)[2:], [0.15 * 0.74905, 0.15 * 0.49938], rtol=1e-4)

    class Unmoved(CartPole):
        input_scale = None

        def step(self, x, u):
            return x

    with pytest.raises(ValueError) as info:
        input_scale_from_spec(Unmoved())
    assert (
        str(info.value) == "scale=null needs a coordinate that one step of input moves: set the model's scale"
    )


def test_a_run_of_their_networks_says_what_scale_they_read_and_where_it_came_from():
    from slvsc_torch.build import compose, scale_words

    assert (
        scale_words(compose(["rule=si_wang"]))
        == "inputs: x / [0.2094, 2.4, 2.094, 1.5] (the plant's input_scale)"
    )
    assert scale_words(compose(["rule=si_wang", "plant=acrobot"])).endswith(
        "(from the plant's spec and a bump test (slvsc_torch/control/surface.py))"
    )
    given = ["rule=si_wang", "plant=acrobot", "critic.model.scale=[1,1,1,1]", "actor.model.scale=[1,2,1,1]"]
    assert scale_words(compose(given)) == "inputs: x / [1, 2, 1, 1] (set in the config)"
    assert scale_words(compose([])) is None  # the default's models read the surface: its own line
