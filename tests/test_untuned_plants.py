"""A plant nobody tuned on gets its sliding surface from its spec and one bump test
(``control.surface.surface_from_spec``), figures worked out by hand here; a shipped plant keeps the
surface tuned on it; what the rule cannot derive is one line naming what to set."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slvsc_torch.build import validate
from slvsc_torch.config import Config, ConfigError, to_dict
from slvsc_torch.control.surface import bump_acceleration, surface_from_spec
from slvsc_torch.plants import TwoLinkArm
from tests.conftest import small_config
from tests.untuned_plants import HorizontalArm, Servo, SpringChain


def spong_mass_matrix(m1, m2, l1, lc1, lc2, I1, I2, q2):
    """Spong's planar elbow manipulator's D(q) at elbow angle ``q2``, in numpy."""
    c2 = math.cos(q2)
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I1 + I2
    d12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
    return np.array([[d11, d12], [d12, m2 * lc2**2 + I2]])


def test_the_bump_test_of_a_servo_is_its_torque_over_its_inertia():
    assert bump_acceleration(Servo()).tolist() == pytest.approx([0.5 / 0.01], rel=1e-12)


def test_the_bump_test_of_a_coupled_arm_takes_each_joints_largest_response():
    # one Euler step from rest: q' = tau D(0)^-1 B u, so joint i's response to actuator j is
    # |D^-1|_ij F_j, and the test keeps the largest over j
    # uniform 1-m, 1-kg links: lc = l / 2, I = m l^2 / 12
    Dinv = np.linalg.inv(spong_mass_matrix(1.0, 1.0, 1.0, 0.5, 0.5, 1 / 12, 1 / 12, 0.0))
    expected = (np.abs(Dinv) * np.array([4.0, 2.0])).max(1)
    np.testing.assert_allclose(bump_acceleration(HorizontalArm()).numpy(), expected, rtol=1e-12)


def test_the_bump_test_cancels_gravity_by_pushing_both_ways():
    # the vertical arm at its target is not at equilibrium: +F alone would read F - phi(q*)
    arm = TwoLinkArm()
    D = spong_mass_matrix(arm.m1, arm.m2, arm.l1, arm.lc1, arm.lc2, arm.I1, arm.I2, arm.target[1])
    Dinv = np.linalg.inv(D)
    expected = (np.abs(Dinv) * np.array(arm.input_limits)).max(1)
    np.testing.assert_allclose(bump_acceleration(arm).numpy(), expected, rtol=1e-9)


def test_c0_keeps_the_chattering_within_a_quarter_of_the_band_and_the_grid_spans_the_failure_limit():
    # spring chain: a = 20 N / 5 kg = 4 m/s^2 on every cart, tau = 0.02 s, band 0.05 m:
    # c0 = 4 a tau / band = 6.4; delta = c0 x 0.5 m / 2.5 = 1.28
    c0, delta = surface_from_spec(SpringChain(), span=2.5)
    assert c0 == pytest.approx(6.4, rel=1e-12)
    assert delta == pytest.approx([1.28] * 3, rel=1e-12)
    c0, delta = surface_from_spec(SpringChain(), span=4.0)  # a wider grid, a narrower band
    assert delta == pytest.approx([0.8] * 3, rel=1e-12)


def test_each_banded_coordinate_gets_the_slope_of_its_own_band_and_the_others_the_largest():
    # a = 4 m/s^2 on every cart, tau = 0.02 s: c0_i = 4 a tau / band_i = 6.4 (0.05 m) and 3.2 (0.1 m);
    # the third cart has no band and takes the largest, 6.4; delta_i = c0_i x 0.5 m / 2.5
    c0, delta = surface_from_spec(SpringChain(target_band=[0.05, 0.1, None]), span=2.5)
    assert c0 == pytest.approx([6.4, 3.2, 6.4], rel=1e-12)
    assert delta == pytest.approx([1.28, 0.64, 1.28], rel=1e-12)


def test_c0_is_capped_at_a_fifth_of_the_sampling_rate():
    # servo: 4 x 50 x 0.005 / 0.02 = 50 > 0.2 / 0.005 = 40, so the cap sets it; delta = 40 x 1 / 2.5
    c0, delta = surface_from_spec(Servo(), span=2.5)
    assert (c0, delta) == (pytest.approx(40.0, rel=1e-12), pytest.approx([16.0], rel=1e-12))


def test_a_c0_given_is_kept_and_only_delta_derived():
    c0, delta = surface_from_spec(Servo(), span=2.5, c0=5.0)
    assert (c0, delta) == (5.0, pytest.approx([2.0], rel=1e-12))


def test_slopes_given_per_coordinate_each_set_their_own_band():
    # the spring chain's three carts fail past 0.5 m each: delta_i = c0_i x 0.5 / 2.5
    c0, delta = surface_from_spec(SpringChain(), span=2.5, c0=[6.4, 1.0, 2.5])
    assert (c0, delta) == ([6.4, 1.0, 2.5], pytest.approx([1.28, 0.2, 0.5], rel=1e-12))


def user_config(plant: dict, **surface) -> dict:
    data = to_dict(small_config())
    data["plant"] = plant
    data["surface"] = {"c0": None, "delta": None, **surface}
    return data


def test_a_config_that_sets_no_surface_gets_the_rule_on_a_new_plant_and_the_tuned_one_on_a_shipped_plant():
    cfg = validate(user_config({"_target_": "tests.untuned_plants.SpringChain"}))
    assert cfg.surface.c0 == pytest.approx(6.4, rel=1e-12)
    assert cfg.surface.delta == pytest.approx([1.28] * 3, rel=1e-12)
    cfg = validate(user_config({"_target_": "tests.untuned_plants.SpringChain"}, c0=2.0))
    assert cfg.surface.delta == pytest.approx([0.4] * 3, rel=1e-12)
    cfg = validate(user_config({"_target_": "slvsc_torch.plants.TwoLinkArm"}))
    assert (cfg.surface.c0, cfg.surface.delta) == (5.0, [0.5, 0.5])
    cfg = validate(user_config({"_target_": "slvsc_torch.plants.TwoLinkArm"}, c0=7.0))
    assert (cfg.surface.c0, cfg.surface.delta) == (7.0, [0.5, 0.5])  # the tuned delta, as before


@pytest.mark.parametrize(
    ("spec", "names"),
    [
        ({"target_band": [None]}, "surface.c0=null needs a target_band"),
        ({"failure_limits": [None, None]}, "'q' has none: set surface.delta"),
    ],
)
def test_what_the_rule_cannot_derive_is_one_line_naming_what_to_set(spec, names):
    with pytest.raises(ConfigError, match=names) as info:
        validate(user_config({"_target_": "tests.untuned_plants.Servo", **spec}))
    assert "\n" not in str(info.value)
    validate(user_config({"_target_": "tests.untuned_plants.Servo", **spec}, c0=5.0, delta=[1.0]))


@pytest.mark.slow
def test_the_derived_surface_learns_to_hold_a_servo_that_the_two_link_arms_surface_does_not(tmp_path):
    # docs/plants.md, 256 learners: 1.000 with the rule's c0 = 40 against 0.094 with c0 = 5, delta
    # 0.5, whose chattering (0.5 / 5 rad) is five times the 0.02-rad band
    from slvsc_torch.runner import train

    def success(**surface):
        data = user_config({"_target_": "tests.untuned_plants.Servo"}, **surface)
        data.update(learners=64, learn_s=30.0, seed=100, compile="never")
        data["eval"] = to_dict(Config())["eval"]  # the default's 10 episodes of 60 s, as in the table
        data["log"].update(tensorboard=False, figure=False)
        return train(validate(data), tmp_path / str(surface))["success_rate"]

    assert success() >= 0.9
    assert success(c0=5.0, delta=[0.5]) <= 0.4


def test_a_run_says_which_surface_it_uses_and_where_each_half_came_from():
    from slvsc_torch.control.surface import surface_line

    spec = "from the plant's spec and a bump test"
    line = surface_line({"c0": None, "delta": None}, False, 40.0, [16.0])
    assert line.startswith("surface: c0 40, delta [16] (") and spec in line
    assert "c0 set in the config, delta " + spec in surface_line(
        {"c0": 5.0, "delta": None}, False, 5.0, [2.0]
    )
    assert surface_line({"c0": None, "delta": None}, True, 10.0, [2.0, 12.0]).endswith(
        "(the plant's tuned_surface)"
    )
    assert surface_line({"c0": 3.0, "delta": [1.0]}, True, 3.0, [1.0]).endswith("(set in the config)")


def test_a_banded_coordinate_that_one_step_does_not_move_slides_sixteen_times_slower_than_the_others():
    # the ball on a beam: the torque tilts the beam, a = 1 N m / (0.05 + 0.4 x 0.11 x 0.015^2) kg m^2
    # = 19.996 rad/s^2, so the beam's c0 = 4 a 0.01 s / 0.1 rad = 7.998; the ball's speed does not move
    # in one step (the torque reaches it through the beam): its c0 = 7.998 / 4^2 = 0.4999; delta_i =
    # c0_i x 0.5 / 2.5 (both fail at 0.5)
    from scripts.suite.suite_plants import BallBeam

    a = 1.0 / (0.05 + 0.4 * 0.11 * 0.015**2)
    c0, delta = surface_from_spec(BallBeam(), span=2.5)
    beam = 4 * a * 0.01 / 0.1
    assert c0 == pytest.approx([beam / 16, beam], rel=1e-9)
    assert delta == pytest.approx([beam / 16 * 0.2, beam * 0.2], rel=1e-9)


def test_a_banded_coordinate_that_one_step_of_input_does_not_move_gets_a_line_not_a_zero_slope():
    # the ball on a beam: one Euler step of torque tilts the beam's speed, not the ball's
    from scripts.suite.suite_plants import BallBeam

    plant = BallBeam(target_band=(0.05, None))
    assert bump_acceleration(plant)[0] == 0.0
    with pytest.raises(ValueError, match=r"the bump test moves none of 'r': set surface.c0"):
        surface_from_spec(plant, span=2.5)
