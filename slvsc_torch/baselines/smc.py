"""Classical sliding-mode control on the sliding surface, a model-based baseline (Utkin, "Variable
structure systems with sliding modes", IEEE Trans. Automatic Control 22(2), 1977).

It sees D, C and phi of Eq. (1). With ``x' = f(x) + g(x) a``, ``f = (q', D^{-1}(-C q' - phi))`` and
``g = (0, D^{-1} B)`` (Eq. 2), a surface ``sigma = Lambda x`` has ``sigma' = Lambda f + Lambda g a``,
and the control is the equivalent control (``sigma' = 0``) plus a switching term (the reaching law
``sigma' = -k sat(sigma / Phi)``, or ``-k sign(sigma)``), clipped to the plant's ``[-F_i, F_i]``:

    a = (Lambda g)^{-1} (-Lambda f - k sat(sigma / Phi)).

Fully actuated (``m = n``, ``B`` invertible): ``sigma`` is the paper's ``s = c0 q + q'`` of Eq. (3),
one surface per coordinate, ``Lambda = [c0 I, I]``; the boundary layer ``Phi`` defaults to the band
``delta`` of Eq. (5). Under-actuated (``m < n``, the cart-pole): Eq. (3)'s ``s`` has no surface whose
zero dynamics are asymptotically stable (on ``lambda^T s = 0`` the pole oscillates undamped), so
``m`` surfaces ``sigma = Lambda x`` are designed as Utkin and Young (1978, "Methods for constructing
discontinuity planes in multidimensional variable structure systems") do: the linearization at the
origin in regular form (``z = T x``, ``z2' `` carrying the input), LQR on the reduced system ``z1' =
A11 z1 + A12 z2`` with ``z2`` as its input (identity weights), and ``sigma = z2 + K1 z1``, so that the
sliding motion ``z1' = (A11 - A12 K1) z1`` is stable by construction.
"""

from __future__ import annotations

import numpy as np
import torch

from slvsc_torch.baselines.lqr import linearize
from slvsc_torch.control.surface import per_coordinate
from slvsc_torch.plants.base import EulerLagrangePlant

SWITCHINGS = ("sat", "sign")


def regular_form_surface(plant: EulerLagrangePlant) -> tuple[np.ndarray, np.ndarray]:
    """``(Lambda, zero_dynamics)``: the ``(m, 2n)`` surface of Utkin and Young (1978) for the plant
    linearized at the origin (``linearize(continuous=True)``), and the eigenvalues of its sliding motion."""
    from scipy.linalg import solve_continuous_are

    A, B = linearize(plant, continuous=True)
    m = B.shape[1]
    Q = np.linalg.qr(B, mode="complete")[0]
    T = np.vstack((Q.T[m:], Q.T[:m]))  # T B = [0; B2], B2 invertible
    Az = T @ A @ T.T
    A11, A12 = Az[:-m, :-m], Az[:-m, -m:]
    K1 = A12.T @ solve_continuous_are(A11, A12, np.eye(len(A11)), np.eye(m))
    return np.hstack((K1, np.eye(m))) @ T, np.linalg.eigvals(A11 - A12 @ K1)


class SMCController:
    """Equivalent control plus switching on ``sigma = Lambda x``, saturated, for ``n_learners`` at once.

    ``c0``, ``delta``: the surface of Eq. (3) and its band (Eq. 5), used when the plant is fully
    actuated. ``gain``: ``k`` of the reaching law, in units of ``sigma`` per second. ``switching``:
    ``"sat"`` (boundary layer ``Phi``, against chattering) or ``"sign"``. ``boundary``: ``Phi`` per
    surface; ``None`` gives ``delta`` (fully actuated) or 1 (under-actuated).
    """

    def __init__(
        self,
        plant: EulerLagrangePlant,
        c0: float | list[float] = 10.0,
        delta: list[float] | None = None,
        gain: float = 5.0,
        switching: str = "sat",
        boundary: list[float] | None = None,
        n_learners: int = 1,
    ) -> None:
        n, m = plant.n_coords, plant.n_inputs
        if switching not in SWITCHINGS:
            raise ValueError(f"switching={switching!r} is not known; allowed: {list(SWITCHINGS)}")
        if not gain >= 0:
            raise ValueError(f"gain={gain!r} is not allowed; it must be >= 0")
        slopes = per_coordinate("c0", c0, n)
        B = plant.input_matrix
        if m > n or torch.linalg.matrix_rank(B) < m:
            raise ValueError(f"input_matrix of rank {int(torch.linalg.matrix_rank(B))} is not allowed; "
                             f"sliding-mode control needs m = {m} <= n = {n} independent inputs")  # fmt: skip
        if m == n:
            self.Lambda = torch.cat((torch.diag(torch.tensor(slopes)), torch.eye(n)), 1).double()
            self.zero_dynamics = -np.array(slopes)  # q_i' = -c0_i q_i on s = 0
            default = [1.0] * n if delta is None else delta
        else:
            Lambda, self.zero_dynamics = regular_form_surface(plant)
            self.Lambda = torch.from_numpy(Lambda)
            default = [1.0] * m
        boundary = default if boundary is None else boundary
        if len(boundary) != m or not all(b > 0 for b in boundary):
            raise ValueError(f"boundary={list(boundary)!r} is not allowed; it needs {m} numbers > 0")
        self.plant, self.gain, self.switching = plant, float(gain), switching
        self.B = B  # held, not rebuilt per step: a tensor built inside a compiled step's loop fails there
        self.boundary = torch.tensor(boundary, dtype=torch.float64)
        self.limits = torch.tensor(plant.input_limits, dtype=torch.float64)
        self.n_learners = int(n_learners)
        self.device = torch.device("cpu")  # slvsc_torch.control.Controller: where its states live
        try:
            self._f_g(torch.zeros(2 * n, dtype=torch.float64))
        except NotImplementedError as exc:
            raise ValueError(f"plant={plant!r} is not allowed; it gives no D, C, phi: {exc}") from None

    def surface(self, x: torch.Tensor) -> torch.Tensor:
        """``sigma = Lambda x``, shape ``(..., m)``."""
        return x @ self.Lambda.to(x).T

    def _f_g(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``Lambda f`` ``(..., m)`` and ``Lambda g`` ``(..., m, m)`` from D, C, phi (Eq. 1-2)."""
        p, n = self.plant, self.plant.n_coords
        q, qd = x[..., :n], x[..., n:]
        D = p.mass_matrix(q)
        rhs = torch.cat(((-p.velocity_forces(q, qd) - p.potential_forces(q)).unsqueeze(-1),
                         self.B.to(x).expand(*q.shape, -1)), -1)  # fmt: skip
        acc = torch.linalg.solve_ex(D, rhs)[0]  # D^{-1} [-C q' - phi, B]
        L1, L2 = self.Lambda.to(x)[:, :n], self.Lambda.to(x)[:, n:]
        return qd @ L1.T + acc[..., 0] @ L2.T, L2 @ acc[..., 1:]

    def equivalent_control(self, x: torch.Tensor) -> torch.Tensor:
        """``a_eq`` with ``sigma' = 0`` (not clipped)."""
        Lf, Lg = self._f_g(x)
        return torch.linalg.solve_ex(Lg, -Lf.unsqueeze(-1))[0].squeeze(-1)

    @torch.no_grad()
    def act(self, x: torch.Tensor) -> torch.Tensor:
        sigma = self.surface(x)
        if self.switching == "sign":
            reach = torch.sign(sigma)
        else:
            reach = (sigma / self.boundary.to(x)).clamp(-1.0, 1.0)
        Lf, Lg = self._f_g(x)
        a = torch.linalg.solve_ex(Lg, (-Lf - self.gain * reach).unsqueeze(-1))[0].squeeze(-1)
        F = self.limits.to(x)
        return torch.maximum(torch.minimum(a, F), -F)
