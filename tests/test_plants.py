"""Every plant is an Euler-Lagrange system of Eq. (1): D(q) symmetric positive definite (Section 2),
D' - 2C skew-symmetric for the Christoffel C, energy conserved without input or friction, a
differentiable step; and each plant against an outside oracle where one exists."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from slvsc_torch.plants import CartPole, Pendulum

F64 = torch.float64
# frictionless, physical forms (friction is the non-conservative part of C)
PLANTS = {
    "cartpole": lambda **kw: CartPole(mu_c=0.0, mu_p=0.0, **kw),
    "pendulum": lambda **kw: Pendulum(b=0.0, **kw),
}
angles = st.floats(-math.pi, math.pi, allow_nan=False)


def states(plant, seed, n=64, scale=1.0):
    g = torch.Generator().manual_seed(seed)
    return scale * (2 * torch.rand(n, 2 * plant.n_coords, generator=g, dtype=F64) - 1)


@pytest.mark.parametrize("name", sorted(PLANTS))
@settings(max_examples=50, deadline=None)
@given(q=st.lists(angles, min_size=2, max_size=2))
def test_the_inertia_matrix_is_symmetric_positive_definite(name, q):
    plant = PLANTS[name]()
    D = plant.mass_matrix(torch.tensor(q[: plant.n_coords], dtype=F64))
    assert torch.equal(D, D.transpose(-1, -2))
    assert torch.linalg.eigvalsh(D).min() > 0


@pytest.mark.parametrize("name", sorted(PLANTS))
def test_d_dot_minus_two_c_is_skew_symmetric(name):
    """The passivity property of the Christoffel form of C: x^T (D' - 2C) x = 0 for all x."""
    plant = PLANTS[name]()
    n = plant.n_coords
    x = states(plant, 0, scale=2.0)
    q, qd = x[:, :n], x[:, n:]
    _, D_dot = torch.func.jvp(plant.mass_matrix, (q,), (qd,))  # dD/dt = sum_k dD/dq_k q'_k
    N = D_dot - 2 * plant.coriolis_matrix(q, qd)
    torch.testing.assert_close(N, -N.transpose(-1, -2), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", sorted(PLANTS))
def test_energy_is_conserved_without_input_or_friction(name):
    plant = PLANTS[name](integrator="rk4", substeps=2)
    x = states(plant, 1, n=16, scale=0.5)
    e0 = plant.energy(x)
    zero = torch.zeros(16, plant.n_inputs, dtype=F64)
    for _ in range(500):  # 10 s
        x = plant.step(x, zero)
    assert ((plant.energy(x) - e0).abs() / e0.abs().clamp_min(1.0)).max() < 1e-5


@pytest.mark.parametrize("name", sorted(PLANTS))
def test_the_step_is_differentiable(name):
    plant = PLANTS[name]()
    x = states(plant, 2, n=3, scale=0.3).requires_grad_()
    a = torch.full((3, plant.n_inputs), 0.7, dtype=F64, requires_grad=True)
    assert torch.autograd.gradcheck(lambda x, a: plant.step(plant.step(x, a), a), (x, a))


def test_the_pendulum_steps_as_gymnasiums_pendulum_v1():
    """Outside oracle: Gymnasium's PendulumEnv.step (semi-implicit Euler, dt 0.05, theta from upright),
    on states where its speed clip of 8 rad/s does not act."""
    pendulum = pytest.importorskip("gymnasium.envs.classic_control.pendulum")
    env = pendulum.PendulumEnv()
    plant = Pendulum(tau=env.dt, integrator="semi_implicit", input_limits=[env.max_torque])
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(500):
        th, thdot, u = rng.uniform(-math.pi, math.pi), rng.uniform(-6, 6), rng.uniform(-2, 2)
        env.reset()
        env.state = np.array([th, thdot])
        env.step(np.array([u]))
        ours = plant.step(torch.tensor([th, thdot], dtype=F64), torch.tensor([u], dtype=F64))
        if abs(env.state[1]) < env.max_speed:
            worst = max(worst, float(np.abs(ours.numpy() - env.state).max()))
    assert worst < 1e-12
