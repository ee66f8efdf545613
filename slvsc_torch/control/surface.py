"""Sliding surface and utility, paper Eq. (3)-(6)."""

from __future__ import annotations

from collections.abc import Sequence

import torch

Slopes = float | Sequence[float] | torch.Tensor


def slope(c0: Slopes, x: torch.Tensor) -> float | torch.Tensor:
    """``c0`` of Eq. (3) ready to multiply ``x1``: a number as it is, one slope per coordinate as a
    tensor like ``x``.

    The paper's ``c0`` is one number; its argument (on ``s = 0``, ``x1' = -c0 x1``, so ``x1 -> 0``)
    holds coordinate by coordinate for any slopes ``c0_i > 0``, which this project allows:
    docs/literature.md (the 600,000-step noise table) measures what one slope costs the cart-pole.
    """
    if isinstance(c0, (int, float, torch.Tensor)):
        return c0
    return x.new_tensor(list(c0))


def per_coordinate(name: str, c0: Slopes, n: int) -> list[float]:
    """``c0`` as ``n`` slopes, checked: one number > 0, or ``n`` of them (``ValueError`` otherwise)."""
    values = [c0] * n if isinstance(c0, (int, float)) else list(c0)
    if len(values) != n or not all(isinstance(v, (int, float)) and v > 0 for v in values):
        raise ValueError(f"{name}={c0!r} is not allowed; it must be a number > 0 or {n} of them (one each)")
    return [float(v) for v in values]


def sliding_surface(x: torch.Tensor, c0: Slopes) -> torch.Tensor:
    """``s = c0 x1 + x2``, Eq. (3): one component per generalized coordinate.

    ``x = (x1, x2) = (q, q')`` is split in half on the last axis; ``c0`` is one slope or one per
    coordinate (``slope``).
    """
    n = x.shape[-1] // 2
    return slope(c0, x) * x[..., :n] + x[..., n:]


def utility(s: torch.Tensor, delta: torch.Tensor) -> torch.Tensor:
    """Utility ``U(s)``, Eq. (5): 0 when every ``|s_i| < delta_i``, else 1 (in ``s``'s dtype)."""
    inside = (s.abs() < delta).all(dim=-1)
    return (~inside).to(s.dtype)


def discounted_cost(U: torch.Tensor, gamma: float) -> torch.Tensor:
    """``J_0 = sum_i gamma^i U_i``, Eq. (6)-(7a), over the last axis (time) of a finite record."""
    powers = gamma ** torch.arange(U.shape[-1], dtype=U.dtype, device=U.device)
    return (U * powers).sum(-1)


# --- the surface of a plant nobody tuned on -------------------------------------------------------
# The paper gives c0 and delta for the cart-pole only. For a plant without a ``tuned_surface``, where
# the config leaves them null, ``surface_from_spec`` derives them from the plant's spec and one bump
# test (docs/plants.md, "A plant nobody tuned on", measures the rule); the shipped plants keep the
# values tuned on them.
CHATTER_MARGIN = 4.0  # the residual a_i tau / c0 of a coordinate's chattering: 1/4 of its target band
MAX_C0_TAU = 0.2  # the surface's time constant 1/c0 at least 5 sampling periods
# a banded coordinate that one step of input does not move (a ball on a beam) is reached through the
# others, an outer loop around them: it slides this many times slower than the slowest of them
OUTER_LOOP = CHATTER_MARGIN**2


def bump_response(plant) -> torch.Tensor:
    """``G_ij``: how fast one sampling step of actuator ``j`` at ``+F_j`` against ``-F_j`` changes
    ``q_i'``, per second, signed: from rest at ``x = 0``, ``(q_i'(+F_j) - q_i'(-F_j)) / (2 tau)`` after
    one step of actuator ``j`` alone (a bump test: the plant is stepped, not read, and the difference
    cancels a drift such as gravity's). Float64, shape ``(n, m)``."""
    n, limits = plant.n_coords, plant.input_limits
    x0 = torch.zeros(1, 2 * n, dtype=torch.float64)
    G = torch.zeros(n, len(limits), dtype=torch.float64)
    for j, F in enumerate(limits):
        u = torch.zeros(1, len(limits), dtype=torch.float64)
        u[0, j] = F
        G[:, j] = (plant.step(x0, u) - plant.step(x0, -u))[0, n:] / (2.0 * plant.tau)
    return G


def bump_acceleration(plant) -> torch.Tensor:
    """``a_i = max_j |G_ij|`` (``bump_response``): how fast one sampling step of bang-bang input
    changes ``q_i'``, the most over the actuators. Float64, shape ``(n,)``."""
    return bump_response(plant).abs().amax(dim=1)


def decoupling_law(plant, delta: Sequence[float]) -> torch.Tensor | None:
    """The surface action model's weights ``Wa`` (shape ``(m, n)``, each row of unit norm) of the
    bump test's decoupling law, or None unless the plant has as many actuators as coordinates.

    In ``z = s / delta`` one step of input moves ``z' = G_z u`` with ``G_z = diag(1 / delta) G``
    (``bump_response``). Where ``G_z`` is square and invertible (a fully actuated plant), the law
    ``u = F sign(Wa z)`` with ``Wa = -G_z^-1`` makes ``w = G_z^-1 z`` move as ``w_i' = -sign(w_i)``
    (``G`` is per full force; the drift aside): each ``w_i`` slides to 0 on its own, so ``s`` reaches
    the box. An underactuated plant (m < n) has no such law, and its action model starts at the random
    draw (so does an overactuated one, m > n, which has many).
    """
    G = bump_response(plant)
    n, m = G.shape
    if m != n:
        return None
    Gz = G / torch.as_tensor(list(delta), dtype=G.dtype).unsqueeze(-1)
    if torch.linalg.matrix_rank(Gz) < n:
        return None
    W = -torch.linalg.inv(Gz)
    return W / W.norm(dim=-1, keepdim=True)


def surface_from_spec(
    plant, span: float, c0: float | list[float] | None = None
) -> tuple[float | list[float], list[float]]:
    """``(c0, delta)`` for ``plant`` from its spec (sampling period, target band, failure limits) and
    ``bump_acceleration``; a ``c0`` given is kept and only ``delta`` derived.

    - ``c0``: a bang-bang input changes ``s_i`` by about ``a_i tau`` per step, so ``s_i`` chatters about
      0 by that much and ``q_i`` (``q_i' = -c0_i q_i + s_i``) by ``a_i tau / c0_i``: each checked
      coordinate gets the smallest slope that keeps this within ``1 / CHATTER_MARGIN`` of its own target
      band, at most ``MAX_C0_TAU / tau``; a coordinate without a band gets the largest of those, and a
      banded one that one step does not move the slowest over ``OUTER_LOOP``. The paper's one slope is
      the special case of equal bands; one slope for all (the largest) measured 0.672 against 0.922 on
      the Furuta pendulum, whose arm's band is six times its pendulum's, and 0.000 against 0.984 on
      the ball and beam, whose ball the torque reaches through the beam (docs/suite.md). One number is
      returned where the slopes are equal.
    - ``delta_i = c0 L_i / span`` with ``L_i`` the failure limit of ``q_i``: a state at rest on the
      limit has ``z_i = s_i / delta_i = span``, the edge of the critic's grid, so the grid covers every
      state a trial can reach at rest.

    Raises ``ValueError`` naming what is missing: a target band on some coordinate (for ``c0``), a
    failure limit on every coordinate (for ``delta``).
    """
    n = plant.n_coords
    a = bump_acceleration(plant).tolist()
    if c0 is None:
        bands = [(i, b) for i, b in enumerate(plant.target_band) if b is not None]
        if not bands:
            raise ValueError("surface.c0=null needs a target_band on some coordinate; set surface.c0")
        cap = MAX_C0_TAU / plant.tau
        own = {i: min(CHATTER_MARGIN * a[i] * plant.tau / b, cap) for i, b in bands if a[i] > 0.0}
        if not own:  # e.g. a ball on a beam: its speed moves only once the beam has tilted
            names = ", ".join(repr(plant.state_names[i]) for i, _ in bands)
            raise ValueError(
                f"surface.c0=null needs a coordinate with a target band that one sampling step of input "
                f"moves; the bump test moves none of {names}: set surface.c0"
            )
        top, slowest = max(own.values()), min(own.values())
        unmoved = {i for i, _ in bands if a[i] == 0.0}
        slopes_ = [slowest / OUTER_LOOP if i in unmoved else own.get(i, top) for i in range(n)]
        c0 = slopes_[0] if len(set(slopes_)) == 1 else slopes_
    limits = plant.failure_limits[:n]
    missing = [i for i, lim in enumerate(limits) if lim is None]
    if missing:
        name = plant.state_names[missing[0]]
        raise ValueError(
            f"surface.delta=null needs a failure limit on every coordinate; {name!r} has none: "
            "set surface.delta"
        )
    slopes = per_coordinate("surface.c0", c0, n)
    delta = [ci * float(lim) / span for ci, lim in zip(slopes, limits, strict=True)]
    return (float(c0) if isinstance(c0, (int, float)) else slopes), delta


# Si and Wang's networks read the state divided by a scale that their paper gives for the cart-pole
# alone: the failure limits (12 deg, 2.4 m) and 120 deg/s, 1.5 m/s for the rates, which are within 5% of
# the rate that RATE_TIME of full force gives each coordinate in the bump test (0.143 and 0.154 s).
RATE_TIME = 0.15


def input_scale_from_spec(plant) -> list[float]:
    """The divisors of Si and Wang's networks' inputs (``SiWangCritic``, ``SiWangActor``), in the
    plant's state order: its ``input_scale`` where it has one (their cart-pole's), else each
    coordinate's failure limit and each rate ``RATE_TIME a_i`` (``bump_acceleration``), the rate that
    0.15 s of full input gives it. The rule gives Si and Wang's cart-pole scale within 5%. A
    coordinate that one step does not move (a ball on a beam) takes the smallest ratio of rate to limit
    of those it does. Raises ``ValueError`` where a coordinate has no failure limit, or none moves."""
    if plant.input_scale is not None:
        return [float(v) for v in plant.input_scale]
    n = plant.n_coords
    limits = plant.failure_limits[:n]
    missing = [plant.state_names[i] for i, lim in enumerate(limits) if lim is None]
    if missing:
        raise ValueError(
            f"scale=null needs a failure limit on every coordinate; {missing[0]!r} has none: set the "
            "model's scale (one divisor per state)"
        )
    a = bump_acceleration(plant).tolist()
    ratios = [RATE_TIME * ai / float(lim) for ai, lim in zip(a, limits, strict=True) if ai > 0.0]
    if not ratios:
        raise ValueError("scale=null needs a coordinate that one step of input moves: set the model's scale")
    rates = [
        RATE_TIME * ai if ai > 0.0 else min(ratios) * float(lim) for ai, lim in zip(a, limits, strict=True)
    ]
    return [float(lim) for lim in limits] + rates


def surface_line(given: dict, tuned: bool, c0: Slopes, delta: Sequence[float]) -> str:
    """One line saying which surface a run uses and where each half came from: ``given`` is the
    config's ``surface`` before its nulls were filled, ``tuned`` whether the plant has a
    ``tuned_surface``, ``(c0, delta)`` the values in use."""

    def origin(key: str) -> str:
        if given.get(key) is not None:
            return "set in the config"
        if tuned:
            return "the plant's tuned_surface"
        return "from the plant's spec and a bump test (slvsc_torch/control/surface.py)"

    def show(v) -> str:
        return f"{v:.4g}" if isinstance(v, (int, float)) else "[" + ", ".join(f"{x:.4g}" for x in v) + "]"

    where = origin("c0"), origin("delta")
    why = where[0] if where[0] == where[1] else f"c0 {where[0]}, delta {where[1]}"
    return f"surface: c0 {show(c0)}, delta {show(delta)} ({why})"
