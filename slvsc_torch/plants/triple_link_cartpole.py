"""The triple-link inverted pendulum on a cart (n = 4, m = 1): three links in a chain on a driven cart.

The plant of Eltohamy and Kuo (1998), used by Si and Wang (2001) and by He, Ni and Fu (2012), with the
parameters He, Ni and Fu list: cart M = 1.014 kg; link lengths L1 0.43, L2 0.33, L3 0.13 m; centres of
gravity l1 0.37, l2 0.30, l3 0.05 m from each link's lower joint; masses m1 0.4506, m2 0.219,
m3 0.0568 kg; inertias about the centres of gravity I1 0.0042, I2 0.0012, I3 0.00010609 kg m^2;
g = 9.8; viscous friction of the cart on its track Cc = 5.5 N s/m and of each joint b = 0.00026875
N m s; sampling 5 ms, Runge-Kutta (``rk4``).

Coordinates: ``q = (y, theta1, theta2, theta3)``, ``y`` the cart's position (m) and ``theta_i`` the
*absolute* angle of link ``i`` from the upward vertical (rad), positive when the link leans towards
``+y``, so upright is ``q = 0``. Link ``i``'s centre of gravity is at

    (y + sum_{j<i} L_j sin theta_j + l_i sin theta_i,  sum_{j<i} L_j cos theta_j + l_i cos theta_i).

With ``h1 = m1 l1 + (m2 + m3) L1``, ``h2 = m2 l2 + m3 L2``, ``h3 = m3 l3`` (the first moments that
couple each link to the cart), ``J1 = I1 + m1 l1^2 + (m2 + m3) L1^2``, ``J2 = I2 + m2 l2^2 + m3 L2^2``,
``J3 = I3 + m3 l3^2``, and ``a12 = h2 L1``, ``a13 = h3 L1``, ``a23 = h3 L2``, the Lagrangian
``T - V`` with ``T = M y'^2 / 2 + sum_i (m_i |v_i|^2 + I_i theta_i'^2) / 2`` and
``V = g (h1 cos theta1 + h2 cos theta2 + h3 cos theta3)`` gives Eq. (1) with (``c_i = cos theta_i``,
``s_i = sin theta_i``, ``c_ij = cos(theta_i - theta_j)``, ``s_ij = sin(theta_i - theta_j)``)

    D(q) = [[M + m1 + m2 + m3, h1 c1,     h2 c2,     h3 c3    ],
            [h1 c1,            J1,        a12 c12,   a13 c13  ],
            [h2 c2,            a12 c12,   J2,        a23 c23  ],
            [h3 c3,            a13 c13,   a23 c23,   J3       ]]

    C(q, q') = [[Cc, -h1 s1 theta1', -h2 s2 theta2', -h3 s3 theta3'],
                [0,   0,              a12 s12 theta2', a13 s13 theta3'],
                [0,  -a12 s12 theta1', 0,              a23 s23 theta3'],
                [0,  -a13 s13 theta1', -a23 s23 theta2', 0            ]]  +  joint friction

    phi(q) = (0, -g h1 s1, -g h2 s2, -g h3 s3),   u = B a,  B = (1, 0, 0, 0)^T

(``C`` without friction is the Christoffel form, so ``D' - 2C`` is skew-symmetric). The joint friction
acts on the relative rates ``theta1'`` (cart to link 1), ``theta2' - theta1'`` and
``theta3' - theta2'``; in absolute angles it adds ``b [[2, -1, 0], [-1, 2, -1], [0, -1, 1]]`` to the
angle block of ``C``. ``cart_friction=0, joint_friction=0`` switch the viscous friction off.

Coulomb friction (He, Ni and Fu's Eq. 33: 0.07 on the cart, 0.003 at each joint, besides the viscous
terms; ``conf/published/*_triple_link_cartpole.yaml`` sets them, the class's default is 0) adds
``cart_coulomb sgn(y')`` to the cart's row and ``joint_coulomb sgn(r_i)`` at each joint's relative rate
``r_i``, distributed over the angles as the viscous joint terms are. The sign is smoothed,
``sgn(v) ~ tanh(v / coulomb_eps)`` (``coulomb_eps`` 0.05, m/s on the cart and rad/s at the joints): an
exact sign makes the vector field jump at every reversal, where RK4 loses its order and the step its
derivative; 0.05 keeps the stiffest mode the joints' slope ``joint_coulomb / coulomb_eps`` gives the
light top link within RK4's stable range at 5 ms (``tau |lambda| = 1.5`` of the linearization against
RK4's 2.8; 0.02 gives 3.8). It is not linear in ``q'``, so it enters
``velocity_forces`` only; ``coriolis_matrix`` holds the Christoffel and viscous terms.

Input: the force on the cart in newtons, ``a = (F,)``; the motor gives 24.7125 N per volt within
+/-30 V, so ``input_limits = (741.375,)`` N. The force, not the voltage, is the input so that ``B``
stays the unit column the cart-pole has and Omega's ``+/-F`` is the force the plant feels, as on every
other plant here; a command in volts is ``F / 24.7125``.
"""

from __future__ import annotations

import math

import torch

from slvsc_torch.plants.base import EulerLagrangePlant, constant_like

MOTOR_GAIN = 24.7125  # N per volt (Eltohamy and Kuo 1998, as He, Ni and Fu list it)
MAX_VOLTAGE = 30.0  # V


class TripleLinkCartPole(EulerLagrangePlant):
    """The triple-link cart-pole, ``x = (y, theta1, theta2, theta3, y', theta1', theta2', theta3')``,
    absolute link angles from upright; ``a = (F,)`` in N.

    Args:
        M: cart mass, kg. m1, m2, m3: link masses, kg. L1, L2, L3: link lengths, m (``L3`` does not
            enter the dynamics: nothing sits above link 3). l1, l2, l3: distance of each link's centre
            of gravity from its lower joint, m. I1, I2, I3: inertias about the centres of gravity,
            kg m^2. g: gravity, m/s^2. cart_friction: viscous cart-on-track friction ``Cc``, N s/m.
            joint_friction: viscous friction ``b`` of each joint, N m s. cart_coulomb: Coulomb
            friction of the cart on its track, N. joint_coulomb: Coulomb friction of each joint, N m.
            coulomb_eps: the rate at which the smoothed sign ``tanh(v / coulomb_eps)`` reaches 0.76.
        tau, integrator, substeps, input_limits, failure_limits, init_half_width, target_band: as
            ``EulerLagrangePlant``.
    """

    n_coords = 4
    state_names = ("y", "theta1", "theta2", "theta3", "y_dot", "theta1_dot", "theta2_dot", "theta3_dot")
    input_limits = (MOTOR_GAIN * MAX_VOLTAGE,)  # 741.375 N: the motor at +/-30 V
    # Eltohamy and Kuo's (He, Ni and Fu's) failure: the cart beyond 1 m, any link beyond 20 deg
    failure_limits = (1.0, math.radians(20.0), math.radians(20.0), math.radians(20.0), None, None, None, None)
    # He, Ni and Fu: link angles uniform within +/-1 deg; the rates' "small band" is not given, we take
    # +/-1 deg/s on each link; the cart at rest at the centre of its track
    init_half_width = (0.0, *(math.radians(1.0),) * 3, 0.0, *(math.radians(1.0),) * 3)
    # every link within 0.1 rad (5.7 deg, the cart-pole's band; over half the 20-deg failure limit,
    # room for the bang-bang chatter of the short top link); the cart unchecked, as on the cart-pole:
    # its 1-m failure limit already keeps it on the track
    target_band = (None, 0.1, 0.1, 0.1)
    tuned_surface = (20.0, (10.0, 3.5, 3.5, 3.5))  # set once from the LQR: the yaml says how

    def __init__(
        self,
        M: float = 1.014,
        m1: float = 0.4506,
        m2: float = 0.219,
        m3: float = 0.0568,
        L1: float = 0.43,
        L2: float = 0.33,
        L3: float = 0.13,
        l1: float = 0.37,
        l2: float = 0.30,
        l3: float = 0.05,
        I1: float = 0.0042,
        I2: float = 0.0012,
        I3: float = 0.00010609,
        g: float = 9.8,
        cart_friction: float = 5.5,
        joint_friction: float = 0.00026875,
        cart_coulomb: float = 0.0,
        joint_coulomb: float = 0.0,
        coulomb_eps: float = 0.05,
        tau: float = 0.005,
        integrator: str = "rk4",
        substeps: int = 1,
        **spec,
    ) -> None:
        super().__init__(tau=tau, integrator=integrator, substeps=substeps, **spec)
        positive = {"M": M, "m1": m1, "m2": m2, "m3": m3, "L1": L1, "L2": L2, "L3": L3, "l1": l1, "l2": l2,
                    "l3": l3, "I1": I1, "I2": I2, "I3": I3, "g": g, "coulomb_eps": coulomb_eps}  # fmt: skip
        for name, value in positive.items():
            if not value > 0:
                raise ValueError(f"{name}={value!r} is not allowed; it must be > 0")
        frictions = {"cart_friction": cart_friction, "joint_friction": joint_friction,
                     "cart_coulomb": cart_coulomb, "joint_coulomb": joint_coulomb}  # fmt: skip
        for name, value in frictions.items():
            if not value >= 0:
                raise ValueError(f"{name}={value!r} is not allowed; it must be >= 0")
        self.M, self.m1, self.m2, self.m3 = float(M), float(m1), float(m2), float(m3)
        self.L1, self.L2, self.L3 = float(L1), float(L2), float(L3)
        self.l1, self.l2, self.l3 = float(l1), float(l2), float(l3)
        self.I1, self.I2, self.I3, self.g = float(I1), float(I2), float(I3), float(g)
        self.cart_friction, self.joint_friction = float(cart_friction), float(joint_friction)
        self.cart_coulomb, self.joint_coulomb = float(cart_coulomb), float(joint_coulomb)
        self.coulomb_eps = float(coulomb_eps)
        self.derive()
        self.check_spec()

    def derive(self) -> None:
        m1, m2, m3, L1, L2 = self.m1, self.m2, self.m3, self.L1, self.L2
        self.total_mass = self.M + m1 + m2 + m3
        self.h = (m1 * self.l1 + (m2 + m3) * L1, m2 * self.l2 + m3 * L2, m3 * self.l3)
        self.J = (self.I1 + m1 * self.l1**2 + (m2 + m3) * L1**2, self.I2 + m2 * self.l2**2 + m3 * L2**2,
                  self.I3 + m3 * self.l3**2)  # fmt: skip
        self.a12, self.a13, self.a23 = self.h[1] * L1, self.h[2] * L1, self.h[2] * L2

    @property
    def input_matrix(self) -> torch.Tensor:
        # the force drives the cart only; the three joints are unactuated (u2 = u3 = u4 = 0)
        return torch.tensor([[1.0], [0.0], [0.0], [0.0]], dtype=torch.float64)

    @staticmethod
    def _angles(q: torch.Tensor):
        t1, t2, t3 = q[..., 1], q[..., 2], q[..., 3]
        return t1, t2, t3, t1 - t2, t1 - t3, t2 - t3

    def mass_matrix(self, q: torch.Tensor) -> torch.Tensor:
        t1, t2, t3, t12, t13, t23 = self._angles(q)
        (h1, h2, h3), (J1, J2, J3) = self.h, self.J
        d01, d02, d03 = h1 * torch.cos(t1), h2 * torch.cos(t2), h3 * torch.cos(t3)
        d12, d13, d23 = self.a12 * torch.cos(t12), self.a13 * torch.cos(t13), self.a23 * torch.cos(t23)
        d00 = constant_like(t1, self.total_mass)
        d11, d22, d33 = (constant_like(t1, J) for J in (J1, J2, J3))
        rows = [[d00, d01, d02, d03], [d01, d11, d12, d13], [d02, d12, d22, d23], [d03, d13, d23, d33]]
        return _matrix(rows)

    def coriolis_matrix(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        t1, t2, t3, t12, t13, t23 = self._angles(q)
        w1, w2, w3 = qd[..., 1], qd[..., 2], qd[..., 3]
        h1, h2, h3 = self.h
        s12, s13, s23 = self.a12 * torch.sin(t12), self.a13 * torch.sin(t13), self.a23 * torch.sin(t23)
        zero = torch.zeros_like(t1)
        b, cc = self.joint_friction, self.cart_friction
        return _matrix([
            [zero + cc, -h1 * torch.sin(t1) * w1, -h2 * torch.sin(t2) * w2, -h3 * torch.sin(t3) * w3],
            [zero, zero + 2 * b, s12 * w2 - b, s13 * w3],
            [zero, -s12 * w1 - b, zero + 2 * b, s23 * w3 - b],
            [zero, -s13 * w1, -s23 * w2 - b, zero + b],
        ])  # fmt: skip

    def velocity_forces(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        """``C(q, q') q'`` in closed form, centripetal terms plus the viscous friction, and the smoothed
        Coulomb friction (not a ``C q'`` term)."""
        t1, t2, t3, t12, t13, t23 = self._angles(q)
        yd, w1, w2, w3 = qd[..., 0], qd[..., 1], qd[..., 2], qd[..., 3]
        h1, h2, h3 = self.h
        s12, s13, s23 = self.a12 * torch.sin(t12), self.a13 * torch.sin(t13), self.a23 * torch.sin(t23)
        b = self.joint_friction
        r1, r2, r3 = w1, w2 - w1, w3 - w2  # the joints' relative rates
        eps, fc = self.coulomb_eps, self.joint_coulomb
        # each joint's friction torque, viscous and Coulomb (Eq. 33), at its relative rate
        f1, f2, f3 = (b * r + fc * torch.tanh(r / eps) for r in (r1, r2, r3))
        centripetal = h1 * torch.sin(t1) * w1**2 + h2 * torch.sin(t2) * w2**2 + h3 * torch.sin(t3) * w3**2
        cart = self.cart_friction * yd + self.cart_coulomb * torch.tanh(yd / eps) - centripetal
        link1 = s12 * w2**2 + s13 * w3**2 + f1 - f2
        link2 = -s12 * w1**2 + s23 * w3**2 + f2 - f3
        link3 = -s13 * w1**2 - s23 * w2**2 + f3
        return torch.stack((cart, link1, link2, link3), dim=-1)

    def potential_forces(self, q: torch.Tensor) -> torch.Tensor:
        g, (h1, h2, h3) = self.g, self.h
        t1, t2, t3 = q[..., 1], q[..., 2], q[..., 3]
        zero = torch.zeros_like(t1)
        return torch.stack((zero, -g * h1 * torch.sin(t1), -g * h2 * torch.sin(t2), -g * h3 * torch.sin(t3)),
                           -1)  # fmt: skip

    def potential_energy(self, q: torch.Tensor) -> torch.Tensor:
        """``V(q) = g (h1 cos theta1 + h2 cos theta2 + h3 cos theta3)``: the centres of gravity's heights."""
        g, (h1, h2, h3) = self.g, self.h
        return g * (h1 * torch.cos(q[..., 1]) + h2 * torch.cos(q[..., 2]) + h3 * torch.cos(q[..., 3]))


def _matrix(rows) -> torch.Tensor:
    return torch.stack([torch.stack(row, -1) for row in rows], -2)
