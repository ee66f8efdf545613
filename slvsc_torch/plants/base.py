"""Euler-Lagrange plant ``D(q) q'' + C(q, q') q' + phi(q) = u``, paper Eq. (1)-(2) and (7c).

A plant is a set of pure tensor functions of the state ``x = (x1, x2) = (q, q')`` (concatenated on the
last axis) and the actuator command ``a``: any leading batch shape, float32 or float64, CPU or CUDA,
no Python loop over the batch, differentiable end to end (back-propagation through many steps works).

The feasible set Omega of Eq. (7) is expressed by an input map ``u = B a``: the paper's cart-pole of
Eq. (22) uses ``B = [1, 1]^T`` (one force F on both rows), and an unactuated joint (the paper's
``u1 = 0`` example) is a zero row of ``B``.

Physical parameters (masses, lengths, inertias, gravity, friction: every float argument of a plant's
constructor but ``tau``) can be bound as tensors: ``plant.with_parameters(plant.parameter_tensors())``
is a copy whose parameters, and the constants a plant ``derive``s from them, are 0-dim float64
tensors. The compiled learning and evaluation steps read the plant that way, from tensors of their
state, so a compiled graph does not hold a plant's numbers as constants and one graph serves every
true plant of a model-error sweep (``scripts/robustness.py``); eager steps call the plant itself.
"""

from __future__ import annotations

import copy
import inspect
import math
from collections.abc import Mapping
from typing import Self

import torch

from slvsc_torch.plants.integrators import get_integrator


def out_of_bounds(x: torch.Tensor, limits: torch.Tensor) -> torch.Tensor:
    """A trial has failed: any ``|x_i| > limit_i``, or a non-finite state (a numerical fault)."""
    return ((x.abs() > limits.to(x.dtype)) | ~x.isfinite()).any(-1)


# A mass matrix of at most this many coordinates is solved by elimination written out element by
# element (``solve_small``), which a compiled step fuses with the plant's other arithmetic; a larger one
# by LAPACK (``torch.linalg.solve_ex``), a call of its own per step.
SMALL_N = 6


def solve_small(D: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """``D^{-1} b`` for ``D (..., n, n)``, ``b (..., n)``: Gaussian elimination without pivoting, unrolled.

    Without pivoting because a mass matrix is symmetric positive definite (Section 2, below Eq. 1), for
    which elimination needs no pivoting and is stable. A singular ``D`` gives a non-finite result,
    which the trainer counts as a failure, as ``solve_ex``'s does.
    """
    n = b.shape[-1]
    A = [[D[..., i, j] for j in range(n)] for i in range(n)]
    r = [b[..., i] for i in range(n)]
    for k in range(n):
        for i in range(k + 1, n):
            f = A[i][k] / A[k][k]
            A[i] = [A[i][j] - f * A[k][j] if j > k else A[i][j] for j in range(n)]
            r[i] = r[i] - f * r[k]
    out: list[torch.Tensor] = [r[0]] * n
    for i in reversed(range(n)):
        s = r[i]
        for j in range(i + 1, n):
            s = s - A[i][j] * out[j]
        out[i] = s / A[i][i]
    return torch.stack(out, -1)


def constant_like(like: torch.Tensor, value: float | torch.Tensor) -> torch.Tensor:
    """``value`` at every element of ``like`` (its shape, dtype and device); unlike ``torch.full_like``
    it takes a 0-dim tensor (a bound physical parameter) without reading its value out of a graph."""
    return torch.zeros_like(like) + value


class EulerLagrangePlant:
    """Base class for sampled Euler-Lagrange plants, paper Eq. (1), (2) and (7c).

    Subclasses give ``n_coords``, ``input_matrix`` (``B``, shape ``(n, m)``) and the terms
    ``mass_matrix`` (``D(q)``), ``velocity_forces`` (``C(q, q') q'``) and ``potential_forces``
    (``phi(q)``). They may override ``accelerations`` with a closed form; the generic one solves
    ``D q'' = u - C q' - phi``.

    The *spec* is what generic code (controller, learning rule, evaluation, logging, plots, the Gym
    adapter) reads, so that a new plant needs no edit of the package. Subclasses declare it as class
    attributes, and the constructor's keyword arguments (config values) override any of them:

    - ``state_names``: the ``2n`` state names, ``q`` then ``q'``;
    - ``input_limits``: ``F_i`` per actuator; Omega is the product of ``{-F_i, +F_i}`` (Eq. 7);
    - ``failure_limits``: per state, ``|x_i|`` beyond it ends a trial (``None``: no limit);
    - ``init_half_width``: per state, starts and restarts are uniform in ``[-w_i, w_i]``;
    - ``target_band``: per coordinate, the success rule's ``|q_i| <= band_i`` after settling
      (``None``: unchecked);
    - ``tuned_surface``: ``(c0, delta)``, the sliding surface (Eq. 3, 5) tuned on this plant, which
      fills ``surface.c0`` and ``surface.delta`` where a config leaves them null (``None``, the
      default: they are derived from the spec, ``control.surface.surface_from_spec``);
    - ``input_scale``: per state, the divisors of Si and Wang's networks' inputs published for this
      plant, which fill a Si-Wang model's ``scale: null`` (``None``: derived from the spec,
      ``control.surface.input_scale_from_spec``).

    Eq. (2) of the paper prints ``x2' = -D^{-1}(u + C x2 + phi)``, which contradicts Eq. (1); this
    class follows Eq. (1), ``x2' = D^{-1}(u - C x2 - phi)``.
    """

    SPEC_ARGS = ("input_limits", "failure_limits", "init_half_width", "target_band")
    n_coords: int
    state_names: tuple[str, ...]
    input_limits: tuple[float, ...]
    failure_limits: tuple[float | None, ...]
    init_half_width: tuple[float, ...]
    target_band: tuple[float | None, ...]
    tuned_surface: tuple[float, tuple[float, ...]] | None = None
    input_scale: tuple[float, ...] | None = None

    def __init__(
        self,
        tau: float = 0.02,
        integrator: str = "euler",
        substeps: int = 1,
        *,
        input_limits: list[float] | None = None,
        failure_limits: list[float | None] | None = None,
        init_half_width: list[float] | None = None,
        target_band: list[float | None] | None = None,
    ) -> None:
        if not tau > 0:
            raise ValueError(f"tau={tau!r} is not allowed; the sampling period must be > 0 s")
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f"substeps={substeps!r} is not allowed; it must be an integer >= 1")
        self.tau = float(tau)
        self.substeps = int(substeps)
        self.integrator_name = integrator
        self._integrate = get_integrator(integrator)
        given = {
            "input_limits": input_limits,
            "failure_limits": failure_limits,
            "init_half_width": init_half_width,
            "target_band": target_band,
        }
        for name, value in given.items():
            if value is not None:
                setattr(self, name, tuple(value))

    # --- physical parameters, as numbers or as tensors ------------------------------------------
    @classmethod
    def parameter_names(cls) -> tuple[str, ...]:
        """The physical parameters: the constructor's float arguments but ``tau``, in its order."""
        sig = inspect.signature(cls)
        return tuple(
            name for name, p in sig.parameters.items() if name != "tau" and isinstance(p.default, float)
        )

    def parameter_tensors(self, device: torch.device | str | None = None) -> dict[str, torch.Tensor]:
        """The physical parameters' values as 0-dim float64 tensors (those held under their own name)."""
        return {
            name: torch.tensor(float(getattr(self, name)), dtype=torch.float64, device=device)
            for name in self.parameter_names()
            if isinstance(getattr(self, name, None), float)
        }

    def with_parameters(self, values: Mapping[str, torch.Tensor]) -> Self:
        """A copy whose parameters are ``values`` (0-dim tensors) and whose derived constants are
        recomputed from them (``derive``); traceable, so a compiled step takes it from its inputs. No
        range check: the values are the constructor's, which checked them."""
        new = copy.copy(self)
        for name, value in values.items():
            setattr(new, name, value)
        new.derive()
        return new

    def derive(self) -> None:
        """Set the constants computed from the parameters (a subclass with any overrides this and
        calls it from its constructor), so that ``with_parameters`` recomputes them from tensors."""

    def check_spec(self) -> None:
        """One ``ValueError`` line for a spec entry of the wrong length or value."""
        n, m = self.n_coords, self.input_matrix.shape[-1]
        # B's entries as numbers for generalized_force: a tensor literal there would be a constant of
        # the compiled graph, which torch 2.13's C++ wrapper leaves undeclared inside a while_loop
        # (a CppCompileError for the acrobot and the triple link before this)
        self.input_rows = tuple(tuple(float(b) for b in row) for row in self.input_matrix.tolist())
        sizes = {"input_limits": (m, "actuator"), "failure_limits": (2 * n, "state"),
                 "init_half_width": (2 * n, "state"), "target_band": (n, "coordinate")}  # fmt: skip
        if self.input_scale is not None and len(self.input_scale) != 2 * n:
            raise ValueError(f"input_scale={self.input_scale!r} needs one divisor per state ({2 * n})")
        if self.tuned_surface is not None and len(self.tuned_surface[1]) != n:
            raise ValueError(f"tuned_surface={self.tuned_surface!r} needs one delta per coordinate ({n})")
        if len(self.state_names) != 2 * n:
            raise ValueError(f"state_names={list(self.state_names)!r} needs {2 * n} names (q, then q')")
        for name, (size, what) in sizes.items():
            values = list(getattr(self, name))
            if len(values) != size:
                raise ValueError(f"{name}={values!r} is not allowed; it needs one value per {what} ({size})")
            for v in values:
                nullable = name in ("failure_limits", "target_band")
                ok = (v is None and nullable) or (
                    isinstance(v, (int, float))
                    and math.isfinite(v)
                    and (v >= 0 if name == "init_half_width" else v > 0)
                )
                if not ok:
                    rule = ">= 0" if name == "init_half_width" else "> 0"
                    allowed = f"numbers {rule}" + (" or null" if nullable else "")
                    raise ValueError(f"{name}={values!r} is not allowed; allowed: {allowed}")

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return tuple(self.state_names[: self.n_coords])

    def failure_limits_tensor(self, like: torch.Tensor) -> torch.Tensor:
        """``failure_limits`` as a tensor, ``None`` as infinity."""
        values = [math.inf if v is None else float(v) for v in self.failure_limits]
        return torch.tensor(values, dtype=like.dtype, device=like.device)

    # --- Eq. (1) terms -------------------------------------------------------------------------
    @property
    def input_matrix(self) -> torch.Tensor:
        """``B`` of shape ``(n_coords, n_inputs)``: ``u = B a`` defines Omega (Section 2)."""
        raise NotImplementedError

    @property
    def n_inputs(self) -> int:
        return len(self.input_limits)

    def mass_matrix(self, q: torch.Tensor) -> torch.Tensor:
        """Inertia matrix ``D(q)``, shape ``(..., n, n)``."""
        raise NotImplementedError

    def coriolis_matrix(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        """``C(q, q')``, shape ``(..., n, n)`` (Coriolis and friction terms)."""
        raise NotImplementedError

    def velocity_forces(self, q: torch.Tensor, qd: torch.Tensor) -> torch.Tensor:
        """The product ``C(q, q') q'``; override where ``C`` alone is singular (0/0 friction)."""
        C = self.coriolis_matrix(q, qd)
        n = qd.shape[-1]  # element by element, not a batched matmul: a compiled step fuses it
        rows = [
            sum((C[..., i, j] * qd[..., j] for j in range(1, n)), C[..., i, 0] * qd[..., 0]) for i in range(n)
        ]
        return torch.stack(rows, -1)

    def potential_forces(self, q: torch.Tensor) -> torch.Tensor:
        """Conservative force ``phi(q)``, shape ``(..., n)``."""
        raise NotImplementedError

    def energy(self, x: torch.Tensor) -> torch.Tensor:
        """Mechanical energy ``q'^T D(q) q' / 2 + V(q)``; needs the subclass's ``potential_energy``."""
        n = self.n_coords
        q, qd = x[..., :n], x[..., n:]
        kinetic = 0.5 * (qd.unsqueeze(-2) @ self.mass_matrix(q) @ qd.unsqueeze(-1)).squeeze(-1).squeeze(-1)
        return kinetic + self.potential_energy(q)

    def potential_energy(self, q: torch.Tensor) -> torch.Tensor:
        """``V(q)`` with ``phi(q) = dV/dq`` (Remark 1: phi is the conservative force)."""
        raise NotImplementedError(f"{type(self).__name__} does not give its potential energy")

    def generalized_force(self, a: torch.Tensor) -> torch.Tensor:
        """``u = B a``: actuator command ``(..., m)`` to generalized force ``(..., n)``."""
        rows = self.__dict__.get("input_rows") or self.input_matrix.tolist()  # check_spec sets it
        zero = torch.zeros_like(a[..., 0])
        return torch.stack([sum((a[..., j] * b for j, b in enumerate(row) if b), zero) for row in rows], -1)

    # --- Eq. (2) ---------------------------------------------------------------------------------
    def el_accelerations(self, q: torch.Tensor, qd: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """``q'' = D(q)^{-1} (u - C(q, q') q' - phi(q))`` by a batched linear solve."""
        rhs = self.generalized_force(a) - self.velocity_forces(q, qd) - self.potential_forces(q)
        D = self.mass_matrix(q)
        # written out for small n: LAPACK's solve is a call per step outside the fused kernel
        # (docs/notes/code_choices.md)
        if self.n_coords <= SMALL_N:
            return solve_small(D, rhs)
        # solve_ex, not solve: solve's error check is an effect in a compiled graph, which inductor's
        # cache refuses (every run of such a plant would then compile from cold); a singular D gives
        # a non-finite state instead of an exception, which the trainer counts as a failure
        return torch.linalg.solve_ex(D, rhs.unsqueeze(-1))[0].squeeze(-1)

    def accelerations(self, q: torch.Tensor, qd: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """Generalized accelerations ``q''``; the generic Euler-Lagrange solve unless overridden."""
        return self.el_accelerations(q, qd, a)

    def dynamics(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """Continuous-time state derivative ``x' = (q', q'')`` for the command ``a``, Eq. (2)."""
        n = self.n_coords
        q, qd = x[..., :n], x[..., n:]
        # a stack of components, not a cat of the halves: inductor's CPU code writes a cat's (..., n)
        # halves with masked vector stores (docs/notes/code_choices.md)
        return torch.stack((*qd.unbind(-1), *self.accelerations(q, qd, a).unbind(-1)), dim=-1)

    def step(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """State after one sampling period ``tau`` with ``a`` held constant (Eq. 7c)."""
        a = a.to(dtype=x.dtype)
        h = self.tau / self.substeps
        for _ in range(self.substeps):
            x = self._integrate(lambda z: self.dynamics(z, a), x, h, self.n_coords)
        return x

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(tau={self.tau}, integrator={self.integrator_name!r}, "
            f"substeps={self.substeps}, input_limits={list(self.input_limits)})"
        )
