"""Claims about the cart-pole plant of paper Section 5.1 (Eq. 19-22), one test per claim.

State order is ours, ``x = (theta, y, theta', y')``; Gymnasium's is ``(y, y', theta, theta')``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from slvsc_torch.plants import THETA_LIMIT, Y_LIMIT, CartPole

EQUATIONS = ("barto", "printed", "florian")
INTEGRATORS = ("euler", "semi_implicit", "rk4")
F64 = torch.float64

# ours (theta, y, theta', y')  <->  Gymnasium's (y, y', theta, theta')
OURS_TO_GYM = [1, 3, 0, 2]
GYM_TO_OURS = [2, 0, 3, 1]


def random_states(
    n: int, seed: int = 0, theta: float = 1.0, y: float = 3.0, vel: float = 3.0
) -> torch.Tensor:
    """``n`` states uniform in ``|theta| < theta``, ``|y| < y``, ``|theta'|, |y'| < vel`` (float64)."""
    gen = torch.Generator().manual_seed(seed)
    scale = torch.tensor([theta, y, vel, vel], dtype=F64)
    return (2.0 * torch.rand(n, 4, generator=gen, dtype=F64) - 1.0) * scale


def random_forces(n: int, seed: int = 1) -> torch.Tensor:
    """Bang-bang forces +-10 N of Section 5.2, shape ``(n, 1)``."""
    gen = torch.Generator().manual_seed(seed)
    return (20.0 * torch.randint(0, 2, (n, 1), generator=gen) - 10.0).to(F64)


def split(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    return x[..., :2], x[..., 2:]


# --- Gymnasium parity (Barto et al. 1983 without friction is CartPole-v1) -------------------------------
@pytest.mark.parametrize(
    ("ours", "gyms"), [("euler", "euler"), ("semi_implicit", "semi-implicit euler")], ids=["euler", "semi"]
)
def test_frictionless_barto_matches_gymnasium_cartpole_step_for_step(ours, gyms):
    from gymnasium.envs.classic_control.cartpole import CartPoleEnv

    env = CartPoleEnv()
    env.kinematics_integrator = gyms
    plant = CartPole(mu_c=0.0, mu_p=0.0, equations="barto", integrator=ours)
    # 2000 states, about 2.5x beyond the failure limits in theta and y.
    x = random_states(2000, seed=2, theta=2.5 * THETA_LIMIT, y=2.5 * Y_LIMIT, vel=3.0)
    for action in (0, 1):
        force = torch.full((len(x), 1), 10.0 if action == 1 else -10.0, dtype=F64)
        ours_next = plant.step(x, force).numpy()
        gym_next = np.empty_like(ours_next)
        for i, state in enumerate(x.numpy()):
            env.state = state[OURS_TO_GYM].copy()
            env.steps_beyond_terminated = None
            env.step(action)
            gym_next[i] = np.asarray(env.state, dtype=np.float64)[GYM_TO_OURS]
        assert np.abs(ours_next - gym_next).max() <= 1e-9


def test_failure_limits_are_gymnasium_and_barto_limits():
    from gymnasium.envs.classic_control.cartpole import CartPoleEnv

    env = CartPoleEnv()
    assert pytest.approx(THETA_LIMIT, abs=1e-15) == env.theta_threshold_radians
    assert env.x_threshold == Y_LIMIT


# --- differentiability ---------------------------------------------------------------------------
@pytest.mark.parametrize("equations", EQUATIONS)
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_step_passes_gradcheck_wrt_state_and_force(integrator, equations):
    # y' kept away from 0, where sgn(y') jumps.
    plant = CartPole(equations=equations, integrator=integrator)
    x = torch.tensor([[0.1, 0.2, -0.5, 0.7], [-0.15, -1.0, 1.2, -0.4], [0.05, 0.0, 0.3, 1.5]], dtype=F64)
    a = torch.tensor([[10.0], [-10.0], [3.0]], dtype=F64)
    x.requires_grad_(True)
    a.requires_grad_(True)
    assert torch.autograd.gradcheck(plant.step, (x, a), eps=1e-6, atol=1e-6, rtol=1e-5)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_backprop_through_50_steps_gives_finite_gradients_matching_finite_differences(integrator):
    plant = CartPole(integrator=integrator)
    x0 = torch.tensor([[0.05, 0.0, 0.1, 0.2], [-0.1, 0.5, -0.3, -0.6]], dtype=F64)
    forces = random_forces(50 * 2, seed=3).reshape(50, 2, 1) * 0.3

    def rollout(x, f):
        for t in range(50):
            x = plant.step(x, f[t])
        return (x**2).sum()

    x0g, fg = x0.clone().requires_grad_(True), forces.clone().requires_grad_(True)
    rollout(x0g, fg).backward()
    assert torch.isfinite(x0g.grad).all() and torch.isfinite(fg.grad).all()
    assert x0g.grad.abs().max() > 0 and fg.grad.abs().max() > 0
    # Directional derivative along a random direction agrees with a central difference.
    v = random_states(2, seed=4, theta=1.0, y=1.0, vel=1.0)
    eps = 1e-6
    with torch.no_grad():
        fd = (rollout(x0 + eps * v, forces) - rollout(x0 - eps * v, forces)) / (2 * eps)
    assert (x0g.grad * v).sum().item() == pytest.approx(fd.item(), rel=1e-5, abs=1e-8)


# --- Section 2 claims: D symmetric positive definite; input map u = B a ----------------------------------
@settings(max_examples=200, deadline=None)
@given(
    theta=st.floats(-100.0, 100.0),
    y=st.floats(-100.0, 100.0),
    m_c=st.floats(0.01, 100.0),
    m=st.floats(0.01, 100.0),
    l=st.floats(0.01, 10.0),
)
def test_barto_mass_matrix_is_symmetric_positive_definite(theta, y, m_c, m, l):
    plant = CartPole(m_c=m_c, m=m, l=l, equations="barto")
    D = plant.mass_matrix(torch.tensor([theta, y], dtype=F64))
    assert torch.equal(D, D.T)
    eig = torch.linalg.eigvalsh(D)
    # det D = m l^2 (4/3 (m_c + m) - m cos^2) >= m l^2 (4/3 m_c + m/3) > 0
    assert eig.min() > 0
    assert torch.linalg.cholesky_ex(D).info == 0


def test_barto_input_matrix_leaves_pole_joint_unactuated():
    plant = CartPole(equations="barto")
    assert torch.equal(plant.input_matrix, torch.tensor([[0.0], [1.0]], dtype=F64))
    u = plant.generalized_force(torch.tensor([[10.0], [-10.0]], dtype=F64))
    assert torch.equal(u, torch.tensor([[0.0, 10.0], [0.0, -10.0]], dtype=F64))  # u1 = 0 (Section 2)


def test_printed_eq22_input_matrix_applies_the_force_to_both_rows():
    plant = CartPole(equations="printed")
    assert torch.equal(plant.input_matrix, torch.tensor([[1.0], [1.0]], dtype=F64))
    u = plant.generalized_force(torch.tensor([[10.0]], dtype=F64))
    assert torch.equal(u, torch.tensor([[10.0, 10.0]], dtype=F64))  # u = [F, F], Omega of Section 5.1


# --- Eq. (22) findings ---------------------------------------------------------------------------------
def test_eq22_el_solve_reproduces_printed_eq19_20_where_cos_theta_is_nonzero():
    plant = CartPole(equations="printed")
    x = random_states(4000, seed=5, theta=math.pi, y=3.0, vel=5.0)
    x = x[x[:, 0].cos().abs() > 0.05]
    a = random_forces(len(x), seed=6)
    q, qd = split(x)
    closed, el = plant.accelerations(q, qd, a), plant.el_accelerations(q, qd, a)
    assert ((el - closed).abs() / (closed.abs() + 1.0)).max() <= 1e-10


def test_eq22_el_solve_does_not_reproduce_barto_form():
    printed, barto = CartPole(equations="printed"), CartPole(equations="barto")
    x = random_states(2000, seed=7, theta=1.0, y=3.0, vel=3.0)
    a = random_forces(len(x), seed=8)
    q, qd = split(x)
    diff = (printed.el_accelerations(q, qd, a) - barto.accelerations(q, qd, a)).abs()
    assert diff.max() > 1.0  # rad/s^2 or m/s^2: a model difference, not round-off
    assert diff[:, 0].median() > 0.5  # theta'' differs by O(1) rad/s^2 in a typical state
    # At upright rest the printed bracket [-F ...] is not divided by (m_c + m): theta'' is 1.1x Barto's.
    q0, qd0, f = (
        torch.zeros(1, 2, dtype=F64),
        torch.zeros(1, 2, dtype=F64),
        torch.full((1, 1), 10.0, dtype=F64),
    )
    ratio = printed.el_accelerations(q0, qd0, f)[0, 0] / barto.accelerations(q0, qd0, f)[0, 0]
    assert ratio.item() == pytest.approx(barto.m_c + barto.m, rel=1e-12)


@settings(max_examples=200, deadline=None)
@given(theta=st.floats(-math.pi / 2 + 1e-3, math.pi / 2 - 1e-3), y=st.floats(-10.0, 10.0))
def test_eq22_mass_matrix_is_indefinite_with_A1_negative(theta, y):
    plant = CartPole(equations="printed")
    q = torch.tensor([theta, y], dtype=F64)
    A1 = plant.eq22_coefficients(q, torch.zeros(2, dtype=F64))["A1"]
    assert A1 < 0
    eig = torch.linalg.eigvalsh(plant.mass_matrix(q))
    assert eig[0] < 0 < eig[1]  # one negative eigenvalue: not positive definite, contrary to Section 2


def test_barto_el_solve_equals_its_closed_form():
    plant = CartPole(equations="barto")
    x = random_states(2000, seed=9, theta=math.pi, y=3.0, vel=5.0)
    a = random_forces(len(x), seed=10)
    q, qd = split(x)
    closed, el = plant.accelerations(q, qd, a), plant.el_accelerations(q, qd, a)
    assert ((el - closed).abs() / (closed.abs() + 1.0)).max() <= 1e-12


# --- sgn(0) = 0 (Eq. 21): no 0/0 at y' = 0 ---------------------------------------------------------------
def states_at_rest_cart() -> torch.Tensor:
    x = random_states(64, seed=11, theta=1.0, y=2.0, vel=2.0)
    x[:, 3] = 0.0
    return x


@pytest.mark.parametrize("equations", EQUATIONS)
def test_step_and_dynamics_have_no_nan_at_zero_cart_velocity(equations):
    plant = CartPole(equations=equations, integrator="rk4")
    x = states_at_rest_cart().requires_grad_(True)
    a = random_forces(len(x), seed=12)
    out = torch.cat((plant.dynamics(x, a), plant.step(x, a)), dim=-1)
    assert torch.isfinite(out).all()
    out.sum().backward()
    assert torch.isfinite(x.grad).all()


@pytest.mark.parametrize("equations", ["barto", "printed"])
def test_euler_lagrange_terms_have_no_nan_at_zero_cart_velocity(equations):
    plant = CartPole(equations=equations)
    x = states_at_rest_cart().requires_grad_(True)
    a = random_forces(len(x), seed=13)
    q, qd = split(x)
    C = plant.coriolis_matrix(q, qd)
    terms = (C, plant.velocity_forces(q, qd), plant.el_accelerations(q, qd, a))
    assert all(torch.isfinite(t).all() for t in terms)
    assert torch.equal(C[..., 1, 1], torch.zeros_like(C[..., 1, 1]))  # Coulomb entry set to 0 at y' = 0
    sum(t.sum() for t in terms).backward()
    assert torch.isfinite(x.grad).all()


@pytest.mark.parametrize("equations", EQUATIONS)
def test_cart_friction_vanishes_at_zero_cart_velocity(equations):
    x = states_at_rest_cart()
    a = random_forces(len(x), seed=14)
    q, qd = split(x)
    with_friction = CartPole(equations=equations, mu_c=0.5).accelerations(q, qd, a)
    without = CartPole(equations=equations, mu_c=0.0).accelerations(q, qd, a)
    torch.testing.assert_close(with_friction, without, rtol=0, atol=1e-12)


def test_florian_form_has_no_state_only_euler_lagrange_terms():
    plant = CartPole(equations="florian")
    q = torch.zeros(2, dtype=F64)
    with pytest.raises(NotImplementedError, match="florian"):
        plant.coriolis_matrix(q, q)


# --- Florian (2007) friction model ---------------------------------------------------------------------
def test_florian_without_cart_friction_equals_barto():
    x = random_states(2000, seed=15, theta=math.pi, y=3.0, vel=5.0)
    a = random_forces(len(x), seed=16)
    q, qd = split(x)
    florian = CartPole(equations="florian", mu_c=0.0, mu_p=0.01).accelerations(q, qd, a)
    barto = CartPole(equations="barto", mu_c=0.0, mu_p=0.01).accelerations(q, qd, a)
    torch.testing.assert_close(florian, barto, rtol=0, atol=1e-12)


def test_florian_friction_differs_from_barto_by_friction_sized_amounts():
    mu_c = 0.0005
    x = random_states(2000, seed=17, theta=1.0, y=3.0, vel=3.0)
    a = random_forces(len(x), seed=18)
    q, qd = split(x)
    florian = CartPole(equations="florian", mu_c=mu_c).accelerations(q, qd, a)
    barto = CartPole(equations="barto", mu_c=mu_c).accelerations(q, qd, a)
    diff = (florian - barto).abs().max()
    # Barto's cart friction is the force mu_c sgn(y'); Florian's is mu_c |N_c| with N_c ~ (m_c + m) g ~ 11 N:
    # the difference is O(mu_c g), far below the O(1-10) accelerations the +-10 N force causes.
    assert 0 < diff < 10 * mu_c * 9.8


@pytest.mark.parametrize("mu_c", [0.0005, 0.3])
def test_florian_accelerations_satisfy_newton_euler_with_coulomb_friction(mu_c):
    plant = CartPole(equations="florian", mu_c=mu_c, mu_p=0.01)
    x = random_states(2000, seed=19, theta=math.pi, y=3.0, vel=25.0)  # includes N_c < 0 (fast spin)
    a = random_forces(len(x), seed=20)
    q, qd = split(x)
    thetaacc, yacc = plant.accelerations(q, qd, a).unbind(-1)
    theta, theta_dot, y_dot, F = x[:, 0], x[:, 2], x[:, 3], a[:, 0]
    sin, cos, M, ml, l, g = theta.sin(), theta.cos(), plant.total_mass, plant.ml, plant.l, plant.g
    normal = M * g - ml * (thetaacc * sin + theta_dot**2 * cos)
    assert (normal < 0).any()
    friction = mu_c * normal.abs() * torch.sign(y_dot)  # opposes the cart's motion whatever the sign of N_c
    cart = M * yacc + ml * (cos * thetaacc - sin * theta_dot**2) - F + friction
    pole = (4.0 / 3.0) * l * thetaacc + cos * yacc - g * sin + plant.mu_p * theta_dot / ml
    assert cart.abs().max() < 1e-9 and pole.abs().max() < 1e-9


def test_florian_negative_normal_force_is_resolved_without_nan():
    plant = CartPole(equations="florian", mu_c=0.3, integrator="rk4")
    # Pole spinning fast over the top: centripetal pull lifts the cart, N_c < 0.
    x = torch.tensor([[0.0, 0.0, 20.0, 1.0], [0.3, 0.0, -25.0, -2.0]], dtype=F64, requires_grad=True)
    a = torch.tensor([[10.0], [-10.0]], dtype=F64)
    q, qd = split(x)
    thetaacc = plant.accelerations(q, qd, a)[:, 0]
    normal = plant.total_mass * plant.g - plant.ml * (
        thetaacc * q[:, 0].sin() + qd[:, 0] ** 2 * q[:, 0].cos()
    )
    assert (normal < 0).all()
    out = plant.step(x, a)
    assert torch.isfinite(out).all()
    out.sum().backward()
    assert torch.isfinite(x.grad).all()


# --- energy ------------------------------------------------------------------------------------------------
SWINGING = torch.tensor(
    [
        [0.5, 0.0, 0.0, 0.0],  # released 0.5 rad from upright: falls and swings through the bottom
        [math.pi - 0.5, 0.0, 0.0, 0.0],  # hanging pendulum, 0.5 rad amplitude
        [0.0, 0.0, 8.0, 0.0],  # spinning over the top
        [1.0, 0.0, -2.0, 1.0],
        [3.0, 0.0, 0.0, 0.5],
    ],
    dtype=F64,
)


def test_frictionless_unforced_rk4_conserves_energy_over_10_s():
    # RK4 at h = tau = 0.02 s drifts up to 1e-5 (spinning state); substeps=2 (h = 0.01 s) gives < 4e-7.
    plant = CartPole(mu_c=0.0, mu_p=0.0, integrator="rk4", substeps=2)
    x, a = SWINGING.clone(), torch.zeros(len(SWINGING), 1, dtype=F64)
    e0 = plant.energy(x)
    drift = torch.zeros_like(e0)
    for _ in range(int(round(10.0 / plant.tau))):
        x = plant.step(x, a)
        drift = torch.maximum(drift, (plant.energy(x) - e0).abs())
    assert (drift / e0.abs()).max() < 1e-6


def test_friction_dissipates_energy():
    plant = CartPole(mu_c=0.05, mu_p=0.01, integrator="rk4", substeps=2)
    x, a = SWINGING.clone(), torch.zeros(len(SWINGING), 1, dtype=F64)
    e0 = plant.energy(x)
    for _ in range(100):
        x = plant.step(x, a)
    assert (plant.energy(x) < e0).all()


# --- batching, dtype, device ------------------------------------------------------------------------------
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("batch", [(), (3,), (2, 5)], ids=["scalar", "3", "2x5"])
@pytest.mark.parametrize("equations", EQUATIONS)
def test_step_accepts_any_leading_batch_shape_and_keeps_dtype(batch, dtype, equations):
    plant = CartPole(equations=equations, integrator="rk4")
    x = random_states(max(1, math.prod(batch)), seed=21).reshape(*batch, 4).to(dtype)
    a = random_forces(max(1, math.prod(batch)), seed=22).reshape(*batch, 1).to(dtype)
    out = plant.step(x, a)
    assert out.shape == (*batch, 4) and out.dtype == dtype
    assert plant.dynamics(x, a).shape == (*batch, 4)
    if equations != "florian":
        q, qd = split(x)
        assert plant.el_accelerations(q, qd, a).shape == (*batch, 2)
        assert plant.mass_matrix(q).shape == (*batch, 2, 2)


@pytest.mark.parametrize("equations", EQUATIONS)
def test_batched_step_equals_per_element_loop(equations):
    plant = CartPole(equations=equations, integrator="rk4")
    x = random_states(24, seed=23).reshape(2, 3, 4, 4)
    a = random_forces(24, seed=24).reshape(2, 3, 4, 1)
    batched = plant.step(x, a).reshape(-1, 4)
    looped = torch.stack(
        [plant.step(xi, ai) for xi, ai in zip(x.reshape(-1, 4), a.reshape(-1, 1), strict=True)]
    )
    torch.testing.assert_close(batched, looped, rtol=0, atol=1e-13)


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
@pytest.mark.parametrize("equations", EQUATIONS)
def test_step_on_cuda_matches_cpu(equations):
    plant = CartPole(equations=equations, integrator="rk4")
    x, a = random_states(256, seed=25), random_forces(256, seed=26)
    out = plant.step(x.cuda(), a.cuda())
    assert out.device.type == "cuda"
    torch.testing.assert_close(out.cpu(), plant.step(x, a), rtol=0, atol=1e-12)


# --- constructor validation ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        ({"tau": 0.0}, r"tau=0\.0 .*> 0"),
        ({"tau": -0.02}, r"tau=-0\.02 .*> 0"),
        ({"substeps": 0}, r"substeps=0 .*integer >= 1"),
        ({"substeps": 2.5}, r"substeps=2\.5 .*integer >= 1"),
        ({"integrator": "leapfrog"}, r"integrator='leapfrog' .*allowed: \['euler', 'rk4', 'semi_implicit'\]"),
        ({"equations": "lagrange"}, r"equations='lagrange' .*allowed: \['barto', 'printed', 'florian'\]"),
        ({"m": -0.1}, r"m=-0\.1 .*> 0"),
        ({"m_c": -1.0}, r"m_c=-1\.0 .*> 0"),
        ({"l": 0.0}, r"l=0\.0 .*> 0"),
        ({"mu_c": -0.001}, r"mu_c=-0\.001 .*>= 0"),
    ],
    ids=lambda v: next(iter(v)) if isinstance(v, dict) else None,
)
def test_bad_constructor_input_raises_value_error_naming_field_value_and_allowed(kwargs, expected):
    with pytest.raises(ValueError, match=expected):
        CartPole(**kwargs)


# --- compiled step (slow: inductor compiles C++) ----------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("equations", EQUATIONS)
def test_compiled_step_equals_eager_step(equations):
    from slvsc_torch.plants.compiled import compiled_step

    plant = CartPole(equations=equations, integrator="rk4")
    x, a = random_states(256, seed=27).float(), random_forces(256, seed=28).float()
    torch.testing.assert_close(compiled_step(plant)(x, a), plant.step(x, a), rtol=1e-5, atol=1e-5)


@pytest.mark.slow
def test_aot_compiled_step_equals_eager_step_for_any_batch_shape():
    from slvsc_torch.plants.compiled import aot_compiled_step

    plant = CartPole(integrator="rk4")
    step = aot_compiled_step(plant, dtype=torch.float32)
    for shape in [(4,), (3, 4), (2, 5, 4)]:
        n = math.prod(shape[:-1])
        x = random_states(n, seed=29).float().reshape(shape)
        a = random_forces(n, seed=30).float().reshape(*shape[:-1], 1)
        torch.testing.assert_close(step(x, a), plant.step(x, a), rtol=1e-5, atol=1e-5)
