"""Claims about the fixed-step integrators used for the zero-order-hold sampling of paper Eq. (7c)."""

from __future__ import annotations

import math

import pytest
import torch

from slvsc_torch.plants import INTEGRATORS, CartPole, get_integrator
from slvsc_torch.plants.integrators import euler, rk4, semi_implicit_euler

F64 = torch.float64


def oscillator(x: torch.Tensor) -> torch.Tensor:
    """Unit harmonic oscillator ``q'' = -q`` on ``x = (q, q')`` (one coordinate)."""
    return torch.stack((x[..., 1], -x[..., 0]), dim=-1)


def oscillator_energy(x: torch.Tensor) -> torch.Tensor:
    return 0.5 * (x[..., 0] ** 2 + x[..., 1] ** 2)


def integrate(integrator, x0: torch.Tensor, t_end: float, steps: int) -> torch.Tensor:
    h, x = t_end / steps, x0
    for _ in range(steps):
        x = integrator(oscillator, x, h, 1)
    return x


def test_registry_holds_euler_semi_implicit_and_rk4():
    assert set(INTEGRATORS) == {"euler", "semi_implicit", "rk4"}
    assert get_integrator("euler") is euler
    assert get_integrator("semi_implicit") is semi_implicit_euler
    assert get_integrator("rk4") is rk4


def test_unknown_integrator_raises_value_error_listing_allowed_names():
    with pytest.raises(
        ValueError, match=r"integrator='verlet' .*allowed: \['euler', 'rk4', 'semi_implicit'\]"
    ):
        get_integrator("verlet")


def test_euler_is_one_explicit_step():
    x = torch.tensor([1.0, 2.0], dtype=F64)
    torch.testing.assert_close(euler(oscillator, x, 0.1, 1), x + 0.1 * oscillator(x), rtol=0, atol=0)


def test_semi_implicit_euler_updates_velocity_first_and_positions_from_the_new_velocity():
    x, h = torch.tensor([1.0, 2.0], dtype=F64), 0.1
    qd_new = 2.0 + h * (-1.0)
    expected = torch.tensor([1.0 + h * qd_new, qd_new], dtype=F64)
    torch.testing.assert_close(semi_implicit_euler(oscillator, x, h, 1), expected, rtol=0, atol=1e-15)


@pytest.mark.parametrize(("name", "order"), [("euler", 1), ("semi_implicit", 1), ("rk4", 4)])
def test_global_error_shrinks_with_the_integrators_order(name, order):
    x0 = torch.tensor([1.0, 0.0], dtype=F64)
    exact = torch.tensor([math.cos(1.0), -math.sin(1.0)], dtype=F64)
    errors = [(integrate(INTEGRATORS[name], x0, 1.0, n) - exact).norm().item() for n in (50, 100, 200)]
    observed = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(abs(p - order) < 0.15 for p in observed), observed


def test_semi_implicit_euler_keeps_oscillator_energy_bounded_where_explicit_euler_grows():
    x0 = torch.tensor([1.0, 0.0], dtype=F64)
    e0 = oscillator_energy(x0)
    symplectic = oscillator_energy(integrate(semi_implicit_euler, x0, 100.0, 2000))
    explicit = oscillator_energy(integrate(euler, x0, 100.0, 2000))
    assert abs(symplectic / e0 - 1.0) < 0.05  # bounded oscillation of O(h)
    assert explicit / e0 > 10.0  # (1 + h^2)^N growth


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("name", sorted(INTEGRATORS))
def test_integrators_keep_batch_shape_and_dtype(name, dtype):
    x = torch.randn(2, 3, 2, dtype=dtype)
    out = INTEGRATORS[name](oscillator, x, 0.01, 1)
    assert out.shape == x.shape and out.dtype == dtype


@pytest.mark.parametrize("name", sorted(INTEGRATORS))
def test_substeps_equal_repeated_short_sampling_periods(name):
    coarse = CartPole(tau=0.02, integrator=name, substeps=4)
    fine = CartPole(tau=0.005, integrator=name, substeps=1)
    x = torch.tensor([[0.1, 0.0, 0.5, -0.3], [-0.2, 1.0, -1.0, 0.8]], dtype=F64)
    a = torch.tensor([[10.0], [-10.0]], dtype=F64)
    expected = x
    for _ in range(4):
        expected = fine.step(expected, a)
    torch.testing.assert_close(coarse.step(x, a), expected, rtol=0, atol=1e-15)
