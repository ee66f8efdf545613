"""The triple-link inverted pendulum on a cart: its equations against a Lagrangian written out here from
the link geometry, its upright equilibrium (held at rest, unstable), and a saturated LQR that balances
every start of its start box within its force limit."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import torch

from slvsc_torch.baselines.lqr import LQRController, linearize
from slvsc_torch.evaluation.protocol import evaluate
from slvsc_torch.plants import PLANTS, TripleLinkCartPole
from slvsc_torch.plants.base import out_of_bounds

F64 = torch.float64


def lagrangian_accelerations(p: TripleLinkCartPole, q, qd, force):
    """q'' from d/dt dL/dq' - dL/dq = Q for one state, L = T - V written from the centres of gravity's
    positions (not from the plant's D or phi), Q = B F - dR/dq' with Rayleigh's dissipation R."""

    def centres(q):  # (3, 2): each link's centre of gravity (horizontal, vertical)
        y, t = q[0], q[1:]
        joint_x, joint_z = [y], [torch.zeros((), dtype=q.dtype)]
        for L, th in ((p.L1, t[0]), (p.L2, t[1])):  # each link's lower joint
            joint_x.append(joint_x[-1] + L * torch.sin(th))
            joint_z.append(joint_z[-1] + L * torch.cos(th))
        lc = (p.l1, p.l2, p.l3)
        x = [joint_x[i] + lc[i] * torch.sin(t[i]) for i in range(3)]
        z = [joint_z[i] + lc[i] * torch.cos(t[i]) for i in range(3)]
        return torch.stack([torch.stack(c) for c in zip(x, z, strict=True)])

    masses = torch.tensor((p.m1, p.m2, p.m3), dtype=q.dtype)
    inertias = torch.tensor((p.I1, p.I2, p.I3), dtype=q.dtype)

    def lagrangian(q, qd):
        v = torch.func.jvp(centres, (q,), (qd,))[1]  # the centres' velocities
        links = (masses * (v**2).sum(-1)).sum() + (inertias * qd[1:] ** 2).sum()
        T = 0.5 * p.M * qd[0] ** 2 + 0.5 * links
        V = p.g * (masses * centres(q)[:, 1]).sum()
        return T - V

    def rayleigh(qd):  # cart friction and the three joints' relative rates, viscous and Coulomb
        rel = torch.stack((qd[1], qd[2] - qd[1], qd[3] - qd[2]))
        viscous = 0.5 * p.cart_friction * qd[0] ** 2 + 0.5 * p.joint_friction * (rel**2).sum()
        eps = p.coulomb_eps  # c eps log cosh(v / eps) has the gradient c tanh(v / eps)
        coulomb = eps * (p.cart_coulomb * torch.log(torch.cosh(qd[0] / eps))
                         + p.joint_coulomb * torch.log(torch.cosh(rel / eps)).sum())  # fmt: skip
        return viscous + coulomb

    dL_dq = torch.func.grad(lagrangian, argnums=0)(q, qd)
    p_of = torch.func.grad(lagrangian, argnums=1)  # the momenta dL/dq'
    H = torch.func.jacrev(p_of, argnums=1)(q, qd)  # d^2 L / dq'^2 (the inertia, independently)
    mixed = torch.func.jacrev(p_of, argnums=0)(q, qd)  # d^2 L / dq' dq
    Q = torch.stack((force[0], *(torch.zeros((), dtype=q.dtype),) * 3)) - torch.func.grad(rayleigh)(qd)
    return torch.linalg.solve(H, dL_dq - mixed @ qd + Q)


def random_states(n, seed, angle=1.0, rate=3.0):
    g = torch.Generator().manual_seed(seed)
    scale = torch.tensor([0.5, angle, angle, angle, 1.0, rate, rate, rate], dtype=F64)
    return scale * (2 * torch.rand(n, 8, generator=g, dtype=F64) - 1)


COULOMB = {"cart_coulomb": 0.07, "joint_coulomb": 0.003}  # He, Ni and Fu's Eq. 33
FRICTIONS = {"viscous": {}, "coulomb": COULOMB, "frictionless": {"cart_friction": 0.0, "joint_friction": 0.0}}


@pytest.mark.parametrize("friction", sorted(FRICTIONS))
def test_the_accelerations_are_those_of_the_lagrangian_of_the_link_geometry(friction):
    p = TripleLinkCartPole(**FRICTIONS[friction])
    x = random_states(10, 0)
    F = torch.linspace(-700.0, 700.0, 10, dtype=F64).unsqueeze(-1)
    ours = p.dynamics(x, F)[:, 4:]
    oracle = torch.stack([lagrangian_accelerations(p, xi[:4], xi[4:], f) for xi, f in zip(x, F, strict=True)])
    torch.testing.assert_close(ours, oracle, rtol=1e-10, atol=1e-9)


def test_c_times_q_dot_is_the_closed_form_velocity_forces():
    p = TripleLinkCartPole()
    x = random_states(64, 1)
    q, qd = x[:, :4], x[:, 4:]
    by_matrix = (p.coriolis_matrix(q, qd) @ qd.unsqueeze(-1)).squeeze(-1)
    torch.testing.assert_close(p.velocity_forces(q, qd), by_matrix, rtol=1e-12, atol=1e-12)


def test_coulomb_friction_never_adds_energy_and_takes_some():
    """Released without input, Coulomb friction alone (the viscous terms off) only dissipates: the
    energy falls at every step (up to RK4's round-off at 1.25 ms) and by a visible amount in 1 s."""
    p = TripleLinkCartPole(cart_friction=0.0, joint_friction=0.0, **COULOMB, substeps=4)
    x = random_states(16, 2, angle=0.3, rate=2.0)
    zero = torch.zeros(16, 1, dtype=F64)
    e = [p.energy(x)]
    for _ in range(200):  # 1 s
        x = p.step(x, zero)
        e.append(p.energy(x))
    e = torch.stack(e)
    assert (e[1:] - e[:-1]).max() < 1e-9
    assert ((e[0] - e[-1]) / e[0].abs()).min() > 1e-3


def test_the_upright_equilibrium_is_held_at_rest_with_zero_force():
    p = TripleLinkCartPole()
    x, zero = torch.zeros(8, dtype=F64), torch.zeros(1, dtype=F64)
    assert torch.equal(p.dynamics(x, zero), torch.zeros(8, dtype=F64))
    assert torch.equal(p.step(x, zero), x)


def test_the_upright_equilibrium_is_unstable():
    """Three unstable modes of the linearization, one per link; a 1e-6-rad tilt of the top link grows."""
    p = TripleLinkCartPole()
    A, _ = linearize(p, continuous=True)
    assert (np.linalg.eigvals(A).real > 1e-6).sum() == 3
    x = torch.tensor([0.0, 0.0, 0.0, 1e-6, 0.0, 0.0, 0.0, 0.0], dtype=F64)
    zero = torch.zeros(1, dtype=F64)
    for _ in range(200):  # 1 s
        x = p.step(x, zero)
    assert x[1:4].abs().max() > 1e-3


def test_the_plant_is_registered_with_its_spec():
    p = PLANTS["triple_link_cartpole"]()
    assert p.tau == 0.005 and p.integrator_name == "rk4" and p.n_inputs == 1
    assert p.input_limits == (24.7125 * 30.0,)
    assert p.failure_limits[:4] == (1.0, *(math.radians(20.0),) * 3)
    p2 = TripleLinkCartPole(input_limits=[100.0], cart_friction=0.0)
    assert p2.input_limits == (100.0,) and p2.cart_friction == 0.0
    with pytest.raises(ValueError, match=r"^cart_friction=-1.0 is not allowed; it must be >= 0$"):
        TripleLinkCartPole(cart_friction=-1.0)


def test_the_saturated_lqr_balances_every_vertex_of_the_start_box():
    """The linearized closed loop's peak |q_i| is a convex function of the start, so the 64 vertices of
    the start box (angles and rates; the cart at rest) are its worst starts."""
    p = TripleLinkCartPole()
    lqr = LQRController(p)  # Q = I, R = 1
    w = torch.tensor(p.init_half_width, dtype=F64)
    signs = torch.tensor(list(itertools.product((-1.0, 1.0), repeat=6)), dtype=F64)
    x = torch.zeros(64, 8, dtype=F64)
    x[:, [1, 2, 3, 5, 6, 7]] = signs * w[[1, 2, 3, 5, 6, 7]]
    limits = p.failure_limits_tensor(x)
    failed = torch.zeros(64, dtype=torch.bool)
    for _ in range(int(round(5.0 / p.tau))):
        a = lqr.act(x)
        assert a.abs().max() <= p.input_limits[0]
        x = p.step(x, a)
        failed |= out_of_bounds(x, limits)
    assert not failed.any()
    assert x[:, 1:4].abs().max() < 0.01  # settled upright


@pytest.mark.slow
def test_the_saturated_lqr_balances_1000_random_starts_for_10_s_in_the_protocol():
    p = TripleLinkCartPole()
    r = evaluate(LQRController(p, n_learners=100), p, episodes=10, episode_s=10.0, settle_s=5.0, seed=3)
    assert r.success.all() and r.max_abs.max() < 0.01
