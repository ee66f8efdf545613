"""Sliding surface, utility and discounted cost: paper Eq. (3)-(6) on hand-made states."""

import pytest
import torch

from slvsc_torch.control.surface import discounted_cost, sliding_surface, utility


def test_sliding_surface_is_c0_x1_plus_x2_per_coordinate():
    x = torch.tensor([0.1, 0.2, 0.3, 0.4])
    assert torch.allclose(sliding_surface(x, 10.0), torch.tensor([1.3, 2.4]))


def test_one_slope_per_coordinate_scales_each_coordinate_by_its_own():
    x = torch.tensor([[0.1, 0.2, 0.3, 0.4]])
    assert torch.allclose(sliding_surface(x, [10.0, 1.0]), torch.tensor([[1.3, 0.6]]))
    assert torch.equal(sliding_surface(x, [10.0, 10.0]), sliding_surface(x, 10.0))


def test_sliding_surface_keeps_batch_shape():
    assert sliding_surface(torch.zeros(3, 5, 4), 10.0).shape == (3, 5, 2)


@pytest.mark.parametrize(
    ("s", "expected"),
    [
        ([0.0, 0.0], 0.0),  # on the surface
        ([1.99, -23.9], 0.0),  # inside the box
        ([2.0, 0.0], 1.0),  # |s1| = delta1 is outside: Eq. (5) uses strict <
        ([0.0, -24.5], 1.0),  # one coordinate out is enough
        ([-3.0, 30.0], 1.0),
    ],
)
def test_utility_is_zero_only_inside_the_box(s, expected):
    delta = torch.tensor([2.0, 24.0])
    assert utility(torch.tensor(s), delta).item() == expected


def test_discounted_cost_of_constant_unit_utility_is_geometric_sum():
    gamma, T = 0.95, 200
    J = discounted_cost(torch.ones(T, dtype=torch.float64), gamma)
    assert J.item() == pytest.approx((1 - gamma**T) / (1 - gamma), rel=1e-12)


def test_discounted_cost_sums_each_record_of_a_batch_over_time():
    U = torch.tensor([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]], dtype=torch.float64)
    assert discounted_cost(U, 0.5).tolist() == [1.0 + 0.25, 0.5 + 0.25]  # Eq. (6), one J_0 per record
