"""LQR on the plant linearized at its operating point (the origin, Section 3), a model-based baseline.

The operating point is ``x = 0`` held by the constant command ``a0`` with ``B a0 = phi(0)`` (zero
for the cart-pole and the pendulum; the holding torque of a plant regulated to a target where gravity
acts, such as ``TwoLinkArm``). The sampled plant ``x_{k+1} = f(x_k, a_k)`` (Eq. 7c, the plant's own
integrator and ``tau``) is linearized by autograd through the differentiable plant, ``A = df/dx``,
``B = df/da`` at ``(0, a0)``, and the discrete algebraic Riccati equation is solved by
``scipy.linalg.solve_discrete_are``: ``K = (R + B^T P B)^{-1} B^T P A``, ``a = a0 - K x``. The force
then has to lie in the plant's feasible set: ``output="saturate"`` clips each actuator to
``[-F_i, F_i]`` (the usual saturated LQR; the continuous force is outside the paper's bang-bang
Omega), ``output="bang_bang"`` applies ``F_i sign(a0_i - K_i x)`` (inside Omega, the actuator the
learned controller has).
"""

from __future__ import annotations

import numpy as np
import torch

from slvsc_torch.plants.base import EulerLagrangePlant

OUTPUTS = ("saturate", "bang_bang")


def operating_input(plant: EulerLagrangePlant) -> torch.Tensor:
    """``a0`` with ``B a0 = phi(0)``: the command that holds the plant at rest at ``x = 0`` (float64).

    Least squares, so an unactuated coordinate whose ``phi(0)`` is not zero (no equilibrium) is held as
    nearly as ``B`` allows; the plants here have ``phi(0) = B a0`` exactly.
    """
    B = plant.input_matrix.to(torch.float64)
    phi0 = plant.potential_forces(torch.zeros(plant.n_coords, dtype=torch.float64))
    return torch.linalg.lstsq(B, phi0.unsqueeze(-1)).solution.squeeze(-1)


def linearize(plant: EulerLagrangePlant, continuous: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` at ``x = 0, a = a0`` (``operating_input``), by autograd (float64): of the sampled plant
    ``plant.step`` (Eq. 7c), or with ``continuous=True`` of ``x' = plant.dynamics(x, a)`` (Eq. 2)."""
    x0 = torch.zeros(2 * plant.n_coords, dtype=torch.float64)
    f = plant.dynamics if continuous else plant.step
    A, B = torch.func.jacrev(f, argnums=(0, 1))(x0, operating_input(plant))
    return A.numpy(), B.numpy()


class LQRController:
    """``a = a0 - K x`` for the plant's linearization, saturated or bang-bang, for ``n_learners`` at once.

    ``Q`` (per state) and ``R`` (per actuator) are the diagonal weights of the quadratic cost.
    """

    def __init__(
        self,
        plant: EulerLagrangePlant,
        Q: list[float] | None = None,
        R: list[float] | None = None,
        output: str = "saturate",
        n_learners: int = 1,
    ) -> None:
        from scipy.linalg import solve_discrete_are

        if output not in OUTPUTS:
            raise ValueError(f"output={output!r} is not known; allowed: {list(OUTPUTS)}")
        n2, m = 2 * plant.n_coords, plant.n_inputs
        Qm = np.diag(np.ones(n2) if Q is None else np.asarray(Q, dtype=float))
        Rm = np.diag(np.ones(m) if R is None else np.asarray(R, dtype=float))
        if Qm.shape != (n2, n2) or Rm.shape != (m, m):
            raise ValueError(f"Q needs {n2} entries (one per state) and R {m} (one per actuator)")
        A, B = linearize(plant)
        P = solve_discrete_are(A, B, Qm, Rm)
        self.a0 = operating_input(plant)
        self.K = torch.from_numpy(np.linalg.solve(Rm + B.T @ P @ B, B.T @ P @ A))  # (m, 2n)
        self.closed_loop_radius = float(np.abs(np.linalg.eigvals(A - B @ self.K.numpy())).max())
        self.limits = torch.tensor(plant.input_limits, dtype=torch.float64)
        self.output, self.n_learners = output, int(n_learners)
        self.device = torch.device("cpu")  # slvsc_torch.control.Controller: where its states live

    @torch.no_grad()
    def act(self, x: torch.Tensor) -> torch.Tensor:
        a = self.a0.to(x) - x @ self.K.to(x).T
        F = self.limits.to(x)
        if self.output == "bang_bang":
            return torch.where(a >= 0, F, -F)
        return torch.maximum(torch.minimum(a, F), -F)
