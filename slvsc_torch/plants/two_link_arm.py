"""A fully-actuated planar two-link arm in a vertical plane (n = m = 2), held at a target configuration.

Equations: the planar elbow manipulator of Spong, Hutchinson and Vidyasagar, *Robot Modeling and
Control* (Wiley 2006), Chapter 7: ``q1`` the angle of link 1 from the horizontal, ``q2`` that of link 2
relative to link 1, gravity ``-g`` along the vertical, and Eq. (1) with

    D11 = m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 cos q2) + I1 + I2
    D12 = D21 = m2 (lc2^2 + l1 lc2 cos q2) + I2,        D22 = m2 lc2^2 + I2
    C = [[h q2', h (q1' + q2')], [-h q1', 0]] + b I,     h = -m2 l1 lc2 sin q2  (Christoffel form)
    phi = [(m1 lc1 + m2 l1) g cos q1 + m2 lc2 g cos(q1 + q2),  m2 lc2 g cos(q1 + q2)],   u = (tau1, tau2)

(``I_i`` about link ``i``'s centre of mass, ``b`` a viscous joint friction, 0 by default). Parameters:
Spong's acrobot (M. W. Spong, "The swing up control problem for the Acrobot", IEEE Control Systems
Magazine 15(1), 1995; the defaults of Drake's ``AcrobotPlant``): m1 = m2 = 1 kg, l1 = 1 m (l2 = 2 m
enters only through lc2 and I2), lc1 = 0.5 m, lc2 = 1 m, I1 = 0.083, I2 = 0.33 kg m^2, g = 9.81,
here with both joints actuated.

Section 3 of the paper regulates to the origin and handles another operating point "by shifting the
coordinates": the state this plant exposes is ``x = (q - q_target, q')``, so ``x = 0`` is the target,
and D, C, phi above are evaluated at ``q_target + x1``. Gravity at the target is not zero, so a
bang-bang torque can hold it only by switching (chattering) around the holding torque
``phi(q_target)``. The default target (45 deg, -90 deg) raises link 1 45 deg above the horizontal with
the elbow bent square, link 2 pointing 45 deg below the horizontal: holding torques 17.34 and 6.94 N m.

The sampling period is 10 ms, not the cart-pole's 20 ms: at 20 ms the chattering of these torques on
these inertias keeps the joints, under the best fixed switching law tried (``u = -F sign(D s)``,
c0 = 5), within a median of 0.065 rad after settling, too near the 0.1-rad target band; at 10 ms,
0.028 rad.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from slvsc_torch.plants.base import EulerLagrangePlant, constant_like

DEFAULT_TARGET = (math.pi / 4, -math.pi / 2)


class TwoLinkArm(EulerLagrangePlant):
    """Two-link arm, ``x = (q1 - q1*, q2 - q2*, q1', q2')``, ``a = (tau1, tau2)`` in N m.

    Args:
        m1, m2: link masses, kg. l1: length of link 1, m. lc1, lc2: distance of each link's centre of
            mass from its joint, m. I1, I2: moments of inertia about the centres of mass, kg m^2.
        g: gravity, m/s^2. b: viscous friction of each joint, N m s. target: ``q_target`` (rad),
            the configuration ``x = 0`` stands for.
        tau, integrator, substeps, input_limits, failure_limits, init_half_width, target_band: as
            ``EulerLagrangePlant``.
    """

    n_coords = 2
    state_names = ("q1", "q2", "q1_dot", "q2_dot")
    # The largest holding torques within the failure limits are 21.2 N m (joint 1) and 9.81 N m (joint
    # 2, link 2 horizontal), so 30 and 20 N m hold every configuration a trial may visit, with margins
    # of 1.4 and 2.
    input_limits: tuple[float, ...] = (30.0, 20.0)
    # 0.5 rad about the target on each joint: far enough beyond the starts and the chattering for a
    # controller to recover, near enough that the torques above exceed gravity everywhere inside.
    failure_limits = (0.5, 0.5, None, None)
    # starts within 0.2 rad of the target on each joint, at rest: twice the target band, so that
    # every episode has to be steered into the band, not only held there.
    init_half_width = (0.2, 0.2, 0.0, 0.0)
    target_band = (0.1, 0.1)
    tuned_surface = (5.0, (0.5, 0.5))  # conf/plant/two_link_arm.yaml says how it was set

    def __init__(
        self,
        m1: float = 1.0,
        m2: float = 1.0,
        l1: float = 1.0,
        lc1: float = 0.5,
        lc2: float = 1.0,
        I1: float = 0.083,
        I2: float = 0.33,
        g: float = 9.81,
        b: float = 0.0,
        target: Sequence[float] | None = None,
        tau: float = 0.01,
        integrator: str = "euler",
        substeps: int = 1,
        **spec,
    ) -> None:
        super().__init__(tau=tau, integrator=integrator, substeps=substeps, **spec)
        for name, value in (("m1", m1), ("m2", m2), ("l1", l1), ("lc1", lc1), ("lc2", lc2),
                            ("I1", I1), ("I2", I2), ("g", g)):  # fmt: skip
            if not value > 0:
                raise ValueError(f"{name}={value!r} is not allowed; it must be > 0")
        if not b >= 0:
            raise ValueError(f"b={b!r} is not allowed; it must be >= 0")
        target = DEFAULT_TARGET if target is None else target
        if len(target) != 2 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in target):
            raise ValueError(f"target={list(target)!r} is not allowed; it needs two finite angles (rad)")
        self.m1, self.m2, self.l1 = float(m1), float(m2), float(l1)
        self.lc1, self.lc2 = float(lc1), float(lc2)
        self.I1, self.I2, self.g, self.b = float(I1), float(I2), float(g), float(b)
        self.target = tuple(float(v) for v in target)
        self.check_spec()

    @property
    def input_matrix(self) -> torch.Tensor:
        return torch.eye(2, dtype=torch.float64)

    def configuration(self, x1: torch.Tensor) -> torch.Tensor:
        """The absolute joint angles ``q = q_target + x1`` (Section 3's shift of coordinates)."""
        # the target's angles as numbers, not a tensor literal (a constant of a compiled graph)
        return torch.stack([x1[..., i] + t for i, t in enumerate(self.target)], -1)

    def mass_matrix(self, q: torch.Tensor) -> torch.Tensor:
        m2, l1, lc2, I2 = self.m2, self.l1, self.lc2, self.I2
        c2 = torch.cos(self.configuration(q)[..., 1])
        d11 = self.m1 * self.lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + self.I1 + I2
        d12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
        d22 = constant_like(c2, m2 * lc2**2 + I2)
        return torch.stack((torch.stack((d11, d12), -1), torch.stack((d12, d22), -1)), -2)

    def coriolis_matrix(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        h = -self.m2 * self.l1 * self.lc2 * torch.sin(self.configuration(q)[..., 1])
        qd1, qd2 = qd[..., 0], qd[..., 1]
        b = constant_like(h, self.b)
        row1 = torch.stack((h * qd2 + b, h * (qd1 + qd2)), -1)
        row2 = torch.stack((-h * qd1, b), -1)
        return torch.stack((row1, row2), -2)

    def potential_forces(self, q: torch.Tensor) -> torch.Tensor:
        q = self.configuration(q)
        c1, c12 = torch.cos(q[..., 0]), torch.cos(q[..., 0] + q[..., 1])
        g2 = self.m2 * self.lc2 * self.g * c12
        return torch.stack(((self.m1 * self.lc1 + self.m2 * self.l1) * self.g * c1 + g2, g2), -1)

    def potential_energy(self, q: torch.Tensor) -> torch.Tensor:
        """``V(q)``, the centres of mass at heights ``lc1 sin q1`` and ``l1 sin q1 + lc2 sin(q1 + q2)``."""
        q = self.configuration(q)
        s1, s12 = torch.sin(q[..., 0]), torch.sin(q[..., 0] + q[..., 1])
        return (self.m1 * self.lc1 + self.m2 * self.l1) * self.g * s1 + self.m2 * self.lc2 * self.g * s12

    def holding_torque(self) -> torch.Tensor:
        """``phi(q_target)``: the constant torque that holds the arm at rest at the target."""
        return self.potential_forces(torch.zeros(2, dtype=torch.float64))
