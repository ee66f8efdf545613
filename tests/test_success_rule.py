"""The success rule of the evaluation protocol, on trajectories written by hand.

A learner succeeds when, in every episode, none of the plant's failure limits is crossed (the cart-pole:
|theta| <= 12 deg, |y| <= 2.4 m, a finite state) and |q_i| <= target_band_i for every checked coordinate
and all t >= settle_s (the cart-pole: Figure 2's |theta| <= 0.1 rad after the transient; y unchecked).
A stub plant replays a scripted state sequence, so every expected value below is known before the
protocol runs. All numbers are dyadic (exact in float32), so equality is exact.
"""

import math

import pytest
import torch

from slvsc_torch.evaluation.protocol import evaluate
from slvsc_torch.plants import THETA_LIMIT, CartPole

TAU = 0.25  # s per step
STEPS = 8  # episode_s = 2.0 s
SETTLE = 4  # settle_s = 1.0 s: the band holds for k >= 4
BAND = 0.125  # rad
IN = 0.0625  # inside the band
PAST = 0.140625  # just past the band, still inside the 12 deg failure limit
assert IN < BAND < PAST < THETA_LIMIT


class StubController:
    """Applies no force; only its device, its learner count and ``act`` are read by the protocol."""

    def __init__(self, n_learners: int) -> None:
        self.device = torch.device("cpu")
        self.n_learners = n_learners

    def act(self, x: torch.Tensor) -> torch.Tensor:
        return torch.zeros_like(x[..., :1])


class ScriptedPlant(CartPole):
    """The cart-pole's spec (its failure limits; its band set to BAND), but step ``k`` (1-based)
    returns ``states[k]`` whatever the state and action."""

    def __init__(self, states: torch.Tensor) -> None:
        super().__init__(tau=TAU, target_band=[BAND, None], init_half_width=[0.0, 0.0, 0.0, 0.0])
        self.states = states
        self.k = 0

    def step(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        assert x.shape == self.states.shape[1:] and a.shape == (*x.shape[:-1], 1)
        self.k += 1
        return self.states[self.k].clone()


def script(learners: int = 1, episodes: int = 1, theta: float = IN) -> torch.Tensor:
    """States at k = 0..STEPS, shape (STEPS + 1, N, E, 4): the start at 0, then ``theta`` throughout."""
    states = torch.zeros(STEPS + 1, learners, episodes, 4)
    states[1:, ..., 0] = theta
    return states


def run(states: torch.Tensor, record: bool = False):
    _, n, e, _ = states.shape
    plant = ScriptedPlant(states)
    result = evaluate(
        StubController(n),
        plant,
        episodes=e,
        episode_s=STEPS * TAU,
        settle_s=SETTLE * TAU,
        seed=0,
        record=record,
    )
    assert plant.k == STEPS  # every episode runs its full length
    return result


def expect(result, success, failed, max_abs_theta):
    assert result.success.tolist() == success
    assert result.failed.tolist() == failed
    assert result.checked == ("theta",)  # the cart-pole's y has no target band
    assert result.max_abs[:, 0].tolist() == max_abs_theta


def test_a_pole_held_inside_the_band_succeeds():
    expect(run(script()), [True], [[False]], [IN])


@pytest.mark.parametrize("k", [1, SETTLE, STEPS])
def test_a_cart_past_its_limit_alone_is_a_failure(k):
    states = script()
    states[k:, ..., 1] = 2.5  # |y| > 2.4 m; theta stays inside the band throughout
    expect(run(states), [False], [[True]], [IN])


@pytest.mark.parametrize("k", [1, SETTLE, STEPS])
def test_a_pole_past_its_limit_alone_is_a_failure(k):
    states = script()
    states[k:, ..., 0] = -0.25  # |theta| > 12 deg; the cart stays at 0
    # the failed episode stops on the failing state, whose |theta| is in the record from settle on
    expect(run(states), [False], [[True]], [0.25])


def test_theta_exactly_on_the_band_at_settle_succeeds():
    states = script()
    states[SETTLE, ..., 0] = -BAND  # |theta| == theta_band: the rule is <=
    expect(run(states), [True], [[False]], [BAND])


def test_theta_past_the_band_one_step_before_settle_does_not_count():
    states = script()
    states[SETTLE - 1, ..., 0] = PAST
    expect(run(states), [True], [[False]], [IN])


@pytest.mark.parametrize("k", [SETTLE, STEPS])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_theta_past_the_band_at_or_after_settle_fails_without_a_failure(k, sign):
    states = script()
    states[k, ..., 0] = sign * PAST  # one step outside the band, back inside afterwards
    expect(run(states), [False], [[False]], [PAST])


@pytest.mark.parametrize("component", [0, 1, 2, 3])
def test_a_non_finite_state_is_a_failure(component):
    states = script()
    states[2:, ..., component] = math.nan
    # a NaN |theta| counts as infinitely far from the band
    expect(run(states), [False], [[True]], [math.inf if component == 0 else IN])


def test_a_learner_failing_or_leaving_the_band_in_one_of_several_episodes_fails_overall():
    states = script(learners=3, episodes=3)
    states[1:, 0, 1, 0] = -0.09375  # learner 0: inside the band in every episode, largest |theta| here
    states[5:, 1, 1, 1] = -2.5  # learner 1: the cart leaves in episode 1 only, after settle
    states[6, 2, 2, 0] = PAST  # learner 2: past the band in episode 2 only, no failure
    expect(
        run(states),
        [True, False, False],
        [[False, False, False], [False, True, False], [False, False, False]],
        [0.09375, IN, PAST],
    )


def test_a_failed_episode_stops_where_it_failed():
    states = script()
    states[2, ..., 1] = 2.5  # the cart fails at k = 2 ...
    states[3:, ..., 0] = 0.1875  # ... and what the script does afterwards (past the band) is ignored
    result = run(states, record=True)
    expect(result, [False], [[True]], [IN])
    assert torch.equal(result.trajectory[:3], states[:3, 0, 0])
    assert torch.equal(result.trajectory[3:], states[2, 0, 0].expand(STEPS - 2, 4))
