"""Where the action model starts (``actor.start``) and which weights learning leaves
(``actor.average``): the bump test's decoupling law on a fully actuated plant, worked out here from
the mass matrix by hand, and the mean of the action model's weights over the trial under way,
computed here from the recorded weights."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from slvsc_torch.build import build_controller, build_plant, start_words, validate
from slvsc_torch.config import to_dict
from slvsc_torch.control import OutputMap, SelfLearningController
from slvsc_torch.control.actor import SurfaceActor
from slvsc_torch.control.critic import RBFCritic
from slvsc_torch.control.surface import decoupling_law
from slvsc_torch.learning.adhdp import ADHDP, ADHDPSettings
from slvsc_torch.learning.trainer import Trainer
from slvsc_torch.plants import CartPole
from slvsc_torch.runner import train
from tests.conftest import small_config
from tests.test_untuned_plants import spong_mass_matrix
from tests.untuned_plants import HorizontalArm


def arm_config(**overrides) -> dict:
    data = to_dict(small_config())
    data["plant"] = {"_target_": "tests.untuned_plants.HorizontalArm"}
    data["surface"] = {"c0": None, "delta": None}
    for key, value in overrides.items():
        group, name = key.split(".")
        data[group][name] = value
    return data


def test_the_decoupling_law_inverts_the_bump_response_in_the_scaled_surface_variables():
    # one step from rest: q' = tau D(0)^-1 F u, so G = D^-1 diag(F); in z = s / delta, G_z =
    # diag(1/delta) D^-1 diag(F), and -G_z^-1 = -diag(1/F) D diag(delta), each row of unit norm
    delta = [2.0, 6.0]
    D = spong_mass_matrix(1.0, 1.0, 1.0, 0.5, 0.5, 1 / 12, 1 / 12, 0.0)
    W = -np.diag(1 / np.array([4.0, 2.0])) @ D @ np.diag(delta)
    W /= np.linalg.norm(W, axis=1, keepdims=True)
    np.testing.assert_allclose(decoupling_law(HorizontalArm(), delta).numpy(), W, rtol=1e-9)


def test_an_underactuated_plant_has_no_decoupling_law_and_its_action_model_starts_at_the_random_draw():
    assert decoupling_law(CartPole(), [2.0, 12.0]) is None
    bump, random = (build_controller(small_config(**{"actor.start": s})) for s in ("bump", "random"))
    assert torch.equal(bump.actor.W, random.actor.W)
    assert start_words(small_config()) == "action model from a random draw"


def test_on_a_fully_actuated_plant_every_learner_starts_at_the_law_scaled_as_a_random_draw():
    cfg = validate(arm_config())
    ctrl, plant = build_controller(cfg), build_plant(cfg)
    law = decoupling_law(plant, cfg.surface.delta)
    expected = (0.1 * 2**0.5 * law).to(ctrl.actor.W.dtype).expand_as(ctrl.actor.W)
    torch.testing.assert_close(ctrl.actor.W, expected)
    assert start_words(cfg).startswith("action model from the bump test's decoupling law")
    random = build_controller(validate(arm_config(**{"actor.start": "random"})))
    assert not torch.equal(random.actor.W, ctrl.actor.W)


def test_the_decoupling_law_holds_the_horizontal_arm_with_learning_off_where_random_draws_do_not(tmp_path):
    # the claim of control/surface.py's decoupling_law: each w_i slides to 0, so the arm settles in
    # its band from every start; random directions of Wa hold it from 0.145 of the starts (docs/suite.md)
    def success(start):
        data = arm_config(**{"actor.start": start})
        data.update(learners=16, learning=False, compile="never", seed=100)
        data["eval"].update(episodes=2, episode_s=15.0, settle_s=10.0)
        data["log"].update(tensorboard=False, figure=False)
        return train(validate(data), tmp_path / start)["success_rate"]

    assert success("bump") == 1.0
    assert success("random") <= 0.5


def averaging_trainer(average: bool) -> Trainer:
    n = 6
    critic, actor = RBFCritic(n, dim=2, centers=5, span=2.5), SurfaceActor(n, dim=2)
    critic.init_parameters(3, torch.arange(n), 100, 0.1)
    actor.init_parameters(3, torch.arange(n), 200, 0.1)
    ctrl = SelfLearningController(critic, actor, OutputMap(10.0), 10.0, [2.0, 12.0]).to(torch.float64)
    plant = CartPole(init_half_width=[0.15, 0.5, 0.3, 0.5])
    rule = ADHDP(ctrl, plant, ADHDPSettings(actor_average=average, lr_actor=0.3), seed=3, dtype=torch.float64)
    return Trainer(rule)


def test_learning_leaves_the_mean_of_the_action_models_weights_since_the_last_failure():
    t = averaging_trainer(True)
    W = [t.state["params"]["actor"]["W"].clone()]
    failed = []
    for _ in range(80):
        rec = t.learn_step(record=True)
        W.append(t.state["params"]["actor"]["W"].clone())
        failed.append(rec["failed"].clone())
    W, failed = torch.stack(W).numpy(), torch.stack(failed).numpy()  # (81, N, 1, 2), (80, N)
    assert failed.any() and (~failed.any(0)).any()  # some trials end, some last the whole run
    expected = np.empty_like(W[0])
    for i in range(W.shape[1]):
        ends = np.flatnonzero(failed[:, i])
        first = 0 if len(ends) == 0 else ends[-1] + 1  # the weights after the last failing step on
        expected[i] = W[first:, i].mean(0)
    frozen = t.write_back().actor.W.detach().numpy()
    np.testing.assert_allclose(frozen, expected, rtol=1e-10, atol=1e-12)
    assert not np.allclose(frozen, W[-1])  # the mean, not the last weights
    # learning goes on from the last weights, not from the mean
    last = averaging_trainer(False)
    for _ in range(80):
        last.learn_step()
    np.testing.assert_array_equal(t.state["params"]["actor"]["W"].numpy(), last.state["params"]["actor"]["W"])


def test_with_averaging_off_learning_leaves_the_last_weights():
    t = averaging_trainer(False)
    for _ in range(20):
        t.learn_step()
    assert torch.equal(t.write_back().actor.W, t.state["params"]["actor"]["W"])
    assert "actor_avg" not in t.state


@pytest.mark.parametrize("value", ["zero", "Bump"])
def test_an_unknown_start_is_one_line_naming_the_field_and_what_is_allowed(value):
    from slvsc_torch.config import ConfigError

    with pytest.raises(ConfigError, match=r"actor.start=.* allowed: \['bump', 'random'\]") as info:
        small_config(**{"actor.start": value})
    assert "\n" not in str(info.value)


def test_the_nonlinear_options_linear_term_starts_at_the_law_and_its_network_at_the_random_draw():
    mlp = {"_target_": "slvsc_torch.control.actor.MLPActor", "hidden": 6, "bias": False, "skip": True}
    bump, random = (
        build_controller(validate(arm_config(**{"actor.model": mlp, "actor.start": s})))
        for s in ("bump", "random")
    )
    law = decoupling_law(HorizontalArm(), validate(arm_config()).surface.delta)
    torch.testing.assert_close(
        bump.actor.W, (0.1 * 2**0.5 * law).to(bump.actor.W.dtype).expand_as(bump.actor.W)
    )
    for (name, p), (_, q) in zip(
        bump.actor.net.named_parameters(), random.actor.net.named_parameters(), strict=True
    ):
        assert torch.equal(p, q), name
    no_skip = validate(arm_config(**{"actor.model": {**mlp, "skip": False}}))
    assert start_words(no_skip) == "action model from a random draw"
