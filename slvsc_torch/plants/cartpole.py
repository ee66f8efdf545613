"""The cart-pole of paper Section 5.1, state ``x = (theta, y, theta', y')`` (q = (theta, y), Eq. 22).

Three sets of equations are offered (``equations=``):

- ``"barto"`` (default): Barto, Sutton and Anderson (1983), the model the paper cites as [29]. In it
  the bracket ``[-F - m l theta'^2 sin(theta) + mu_c sgn(y')]`` of Eq. (19) is divided by
  ``(m_c + m)``; this is the physically correct form, and with zero friction it is Gymnasium's
  ``CartPole-v1``.
- ``"printed"``: Eq. (19)-(20) exactly as printed in the paper, without that division (a typo: the
  bracket is a force, so the printed numerator adds m/s^2 to N). Its Euler-Lagrange terms are the
  paper's Eq. (22).
- ``"florian"``: Florian (2007), "Correct equations for the dynamics of the cart-pole system": Coulomb
  cart friction ``mu_c N_c sgn(N_c y')`` proportional to the normal force ``N_c``, which depends on
  ``theta''``; the sign of ``N_c`` is resolved as Florian does (assume ``N_c > 0``, recompute if not).

Finding on Eq. (22), checked in ``tests/test_cartpole.py``: solving ``D q'' + C q' + phi = u`` with the
paper's A1..A7 and ``u = [F, F]`` reproduces the printed Eq. (19)-(20) exactly (to round-off) wherever
``cos(theta) != 0``; it does not reproduce Barto's form. Its ``D`` is not positive definite, contrary to
Section 2: ``A1 < 0`` for ``|theta| < pi/2`` while ``D22 > 0``, so ``D`` is indefinite, and ``A1`` is
singular at ``cos(theta) = 0``. ``A4 = -mu_c sgn(y')/y'`` is 0/0 at ``y' = 0``; only the product
``A4 y' = -mu_c sgn(y')`` enters the dynamics, and that is what this module computes, so no NaN arises.
The physically derived terms of the ``"barto"`` form (``D = [[4/3 m l^2, m l cos], [m l cos, m_c + m]]``,
``u = [0, F]``: an unactuated pole joint, the paper's ``u1 = 0`` case) are symmetric positive definite.
"""

from __future__ import annotations

import math

import torch

from slvsc_torch.plants.base import EulerLagrangePlant, constant_like

EQUATIONS = ("barto", "printed", "florian")


class CartPole(EulerLagrangePlant):
    """Cart-pole of Section 5.1 with the paper's parameters as defaults.

    Args:
        g: gravity, m/s^2. m_c: cart mass, kg. m: pole mass, kg. l: half pole length, m.
        mu_c: cart-on-track friction coefficient. mu_p: pole-on-cart friction coefficient.
        equations: ``"barto"`` (default), ``"printed"`` or ``"florian"``; see the module docstring.
        tau: sampling period, s. integrator: ``"euler"``, ``"semi_implicit"`` or ``"rk4"``.
        substeps: integrator steps per sampling period.
        input_limits, failure_limits, init_half_width, target_band: override the spec (class
            attributes below; see ``EulerLagrangePlant``).

    ``step(x, a)`` and ``dynamics(x, a)`` take ``x`` of shape ``(..., 4)`` and the force ``a`` in
    newtons, shape ``(..., 1)``.
    """

    n_coords = 2
    state_names = ("theta", "y", "theta_dot", "y_dot")
    input_limits = (10.0,)  # Section 5.2: F = +/-10 N
    failure_limits = (math.radians(12.0), 2.4, None, None)  # Barto et al. (1983): 12 deg, 2.4 m
    init_half_width = (0.1, 0.0, 0.0, 0.0)  # theta0 ~ U[-0.1, 0.1] rad, the other states 0
    target_band = (0.1, None)  # Figure 2: |theta| within 0.1 rad; the cart position is unchecked
    # Section 5.2's c0 = 10 and delta1 = 2; the cart's delta2 = 12 instead of 24 (docs/results.md)
    tuned_surface = (10.0, (2.0, 12.0))
    # Si and Wang's (2001) inputs' scale, from the Si lab's code: 12 deg, 2.4 m, 120 deg/s, 1.5 m/s
    input_scale = (math.radians(12.0), 2.4, math.radians(120.0), 1.5)

    def __init__(
        self,
        g: float = 9.8,
        m_c: float = 1.0,
        m: float = 0.1,
        l: float = 0.5,
        mu_c: float = 0.0005,
        mu_p: float = 0.000002,
        equations: str = "barto",
        tau: float = 0.02,
        integrator: str = "euler",
        substeps: int = 1,
        **spec,
    ) -> None:
        super().__init__(tau=tau, integrator=integrator, substeps=substeps, **spec)
        if equations not in EQUATIONS:
            raise ValueError(f"equations={equations!r} is not known; allowed: {list(EQUATIONS)}")
        for name, value in (("g", g), ("m_c", m_c), ("m", m), ("l", l)):
            if not value > 0:
                raise ValueError(f"{name}={value!r} is not allowed; it must be > 0")
        for name, value in (("mu_c", mu_c), ("mu_p", mu_p)):
            if not value >= 0:
                raise ValueError(f"{name}={value!r} is not allowed; it must be >= 0")
        self.g, self.m_c, self.m, self.l = float(g), float(m_c), float(m), float(l)
        self.mu_c, self.mu_p = float(mu_c), float(mu_p)
        self.equations = equations
        self.derive()
        self.check_spec()

    def derive(self) -> None:
        self.total_mass = self.m_c + self.m
        self.ml = self.m * self.l

    @property
    def force_mag(self) -> float:
        """``|F|`` of the one actuator (Section 5.2: 10 N)."""
        return self.input_limits[0]

    # --- closed-form accelerations (fast path; Eq. 19-20 and their variants) ---------------------
    def accelerations(self, q: torch.Tensor, qd: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        theta, theta_dot, y_dot = q[..., 0], qd[..., 0], qd[..., 1]
        F = a[..., 0]
        sin, cos = torch.sin(theta), torch.cos(theta)
        M, ml, l, g = self.total_mass, self.ml, self.l, self.g
        pole_friction = self.mu_p * theta_dot / ml
        if self.equations == "florian":
            return self._florian(sin, cos, theta_dot, y_dot, F)
        cart_friction = self.mu_c * torch.sign(y_dot)
        if self.equations == "barto":
            temp = (F + ml * theta_dot**2 * sin - cart_friction) / M
            thetaacc = (g * sin - cos * temp - pole_friction) / (l * (4.0 / 3.0 - self.m * cos**2 / M))
        else:  # "printed": the bracket of Eq. (19) is not divided by (m_c + m)
            bracket = -F - ml * theta_dot**2 * sin + cart_friction
            thetaacc = (g * sin + cos * bracket - pole_friction) / (l * (4.0 / 3.0 - self.m * cos**2 / M))
        yacc = (F + ml * (theta_dot**2 * sin - thetaacc * cos) - cart_friction) / M
        return torch.stack((thetaacc, yacc), dim=-1)

    def _florian(self, sin, cos, theta_dot, y_dot, F):
        M, ml, l, g, mu_c = self.total_mass, self.ml, self.l, self.g, self.mu_c
        pole_friction = self.mu_p * theta_dot / ml

        def solve(sgn):
            # Pole: (4/3) l th'' + cos y'' = g sin - mu_p th'/(m l); cart: M y'' + m l (cos - mu_c
            # sgn sin) th'' = F + m l th'^2 (sin + mu_c sgn cos) - mu_c sgn M g, with
            # N_c = M g - m l (th'' sin + th'^2 cos); eliminating y'' gives th''.
            rhs_cart = F + ml * theta_dot**2 * (sin + mu_c * sgn * cos) - mu_c * sgn * M * g
            thetaacc = (g * sin - pole_friction - cos * rhs_cart / M) / (
                l * (4.0 / 3.0 - self.m * cos * (cos - mu_c * sgn * sin) / M)
            )
            normal = M * g - ml * (thetaacc * sin + theta_dot**2 * cos)
            return thetaacc, normal

        sgn = torch.sign(y_dot)
        thetaacc, normal = solve(sgn)
        thetaacc_neg, normal_neg = solve(-sgn)
        flip = normal < 0
        thetaacc = torch.where(flip, thetaacc_neg, thetaacc)
        normal = torch.where(flip, normal_neg, normal)
        friction = mu_c * normal * torch.sign(normal * y_dot)
        yacc = (F + ml * (theta_dot**2 * sin - thetaacc * cos) - friction) / M
        return torch.stack((thetaacc, yacc), dim=-1)

    # --- Euler-Lagrange terms, Eq. (1) -------------------------------------------------------
    @property
    def input_matrix(self) -> torch.Tensor:
        # printed/Eq. (22): u = [F, F]; physical form: the pole joint is unactuated, u = [0, F].
        if self.equations == "printed":
            return torch.tensor([[1.0], [1.0]], dtype=torch.float64)
        return torch.tensor([[0.0], [1.0]], dtype=torch.float64)

    def eq22_coefficients(self, q: torch.Tensor, qd: torch.Tensor) -> dict[str, torch.Tensor]:
        """The paper's A1..A7 of Section 5.1 (A4 set to 0 at y' = 0, where it is 0/0)."""
        theta, theta_dot, y_dot = q[..., 0], qd[..., 0], qd[..., 1]
        sin, cos = torch.sin(theta), torch.cos(theta)
        m, l, M, ml = self.m, self.l, self.total_mass, self.ml
        safe_y_dot = torch.where(y_dot == 0, torch.ones_like(y_dot), y_dot)
        return {
            "A1": -(l / cos) * (4.0 / 3.0 - m * cos**2 / M),
            "A2": -self.g * sin / cos,
            "A3": ml * theta_dot * sin + self.mu_p / (ml * cos),
            "A4": torch.where(
                y_dot == 0, torch.zeros_like(y_dot), -self.mu_c * torch.sign(y_dot) / safe_y_dot
            ),
            "A5": constant_like(theta, M),
            "A6": ml * theta_dot * sin,
            "A7": -ml * cos,
        }

    def mass_matrix(self, q: torch.Tensor) -> torch.Tensor:
        self._require_el_form()
        theta = q[..., 0]
        cos = torch.cos(theta)
        if self.equations == "printed":
            A = self.eq22_coefficients(q, torch.zeros_like(q))
            d11, d22 = A["A1"], A["A1"] * A["A5"] / (A["A1"] + A["A7"])
            zero = torch.zeros_like(d11)
            return _matrix(d11, zero, zero, d22)
        d11 = constant_like(theta, 4.0 / 3.0 * self.m * self.l**2)
        d12 = self.ml * cos
        d22 = constant_like(theta, self.total_mass)
        return _matrix(d11, d12, d12, d22)

    def coriolis_matrix(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        self._require_el_form()
        theta, theta_dot, y_dot = q[..., 0], qd[..., 0], qd[..., 1]
        if self.equations == "printed":
            A = self.eq22_coefficients(q, qd)
            den = A["A1"] + A["A7"]
            return -_matrix(
                A["A3"],
                A["A4"],
                (A["A1"] * A["A6"] + A["A3"] * A["A7"]) / den,
                (A["A1"] * A["A4"] + A["A4"] * A["A7"]) / den,
            )
        safe_y_dot = torch.where(y_dot == 0, torch.ones_like(y_dot), y_dot)
        c22 = torch.where(y_dot == 0, torch.zeros_like(y_dot), self.mu_c * torch.sign(y_dot) / safe_y_dot)
        return _matrix(
            constant_like(theta, self.mu_p),
            torch.zeros_like(theta),
            -self.ml * theta_dot * torch.sin(theta),
            c22,
        )

    def velocity_forces(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        """``C q'`` with the Coulomb term computed as ``mu_c sgn(y')`` (never 0/0)."""
        self._require_el_form()
        theta, theta_dot, y_dot = q[..., 0], qd[..., 0], qd[..., 1]
        sin = torch.sin(theta)
        coulomb = self.mu_c * torch.sign(y_dot)  # = -A4 y'
        if self.equations == "printed":
            A = self.eq22_coefficients(q, qd)
            den = A["A1"] + A["A7"]
            row1 = A["A3"] * theta_dot - coulomb
            row2 = (A["A1"] * A["A6"] + A["A3"] * A["A7"]) / den * theta_dot - coulomb
            return -torch.stack((row1, row2), dim=-1)
        row1 = self.mu_p * theta_dot
        row2 = -self.ml * theta_dot**2 * sin + coulomb
        return torch.stack((row1, row2), dim=-1)

    def potential_forces(self, q: torch.Tensor) -> torch.Tensor:
        self._require_el_form()
        theta = q[..., 0]
        if self.equations == "printed":
            A = self.eq22_coefficients(q, torch.zeros_like(q))
            return -torch.stack((A["A2"], A["A2"] * A["A7"] / (A["A1"] + A["A7"])), dim=-1)
        return torch.stack((-self.m * self.g * self.l * torch.sin(theta), torch.zeros_like(theta)), dim=-1)

    def potential_energy(self, q: torch.Tensor) -> torch.Tensor:
        """``m g l cos(theta)``: the pole's centre of mass above the pivot (physical model)."""
        return self.m * self.g * self.l * torch.cos(q[..., 0])

    def energy(self, x: torch.Tensor) -> torch.Tensor:
        """Total mechanical energy ``q'^T D q' / 2 + m g l cos(theta)`` of the physical model."""
        q, qd = x[..., :2], x[..., 2:]
        D = CartPole.mass_matrix(self._physical(), q)
        kinetic = 0.5 * (qd.unsqueeze(-2) @ D @ qd.unsqueeze(-1)).squeeze(-1).squeeze(-1)
        return kinetic + self.m * self.g * self.l * torch.cos(q[..., 0])

    def _physical(self) -> CartPole:
        if self.equations == "barto":
            return self
        return CartPole(self.g, self.m_c, self.m, self.l, self.mu_c, self.mu_p)

    def _require_el_form(self) -> None:
        if self.equations == "florian":
            raise NotImplementedError(
                "equations='florian' has no state-only C(q, q'): its friction depends on q'' "
                "through the normal force; use accelerations() instead"
            )


def _matrix(a11, a12, a21, a22) -> torch.Tensor:
    return torch.stack((torch.stack((a11, a12), -1), torch.stack((a21, a22), -1)), -2)


# Failure limits of Barto et al. (1983), used for trial restarts and the evaluation protocol.
THETA_LIMIT, Y_LIMIT = CartPole.failure_limits[:2]
