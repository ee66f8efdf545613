"""Where the action model starts (``actor.start``): on a fully actuated plant, at the bump test's
decoupling law, worked out here from the mass matrix by hand; elsewhere at the random draw."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from slvsc_torch.build import build_controller, build_plant, start_words, validate
from slvsc_torch.config import to_dict
from slvsc_torch.control.surface import decoupling_law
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
    delta = [2.1, 6.3]  # not float32 numbers: the law is computed in float64
    D = spong_mass_matrix(1.0, 1.0, 1.0, 0.5, 0.5, 1 / 12, 1 / 12, 0.0)
    W = -np.diag(1 / np.array([4.0, 2.0])) @ D @ np.diag(delta)
    W /= np.linalg.norm(W, axis=1, keepdims=True)
    np.testing.assert_allclose(decoupling_law(HorizontalArm(), delta).numpy(), W, rtol=1e-12)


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
    # its band from every start; a random direction of Wa holds every start in 0.145 of the learners
    # (seed 100, 256 learners, docs/suite.md)
    def success(start):
        data = arm_config(**{"actor.start": start})
        data.update(learners=16, learning=False, compile="never", seed=100)
        data["eval"].update(episodes=2, episode_s=15.0, settle_s=10.0)
        data["log"].update(tensorboard=False, figure=False)
        return train(validate(data), tmp_path / start)["success_rate"]

    assert success("bump") == 1.0
    assert success("random") <= 0.5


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
