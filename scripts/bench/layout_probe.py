"""Issue 36, section 2: the default learning update laid out learners-first against learners-last.

A measured prototype, outside the package. The default model (cart-pole surface, 9x9 RBF critic on
``z = s/delta`` with the ``psi u/F`` product terms, 162 weights; surface action model ``u = F
sign(Wa . z)`` with the straight-through tanh gradient; failure cost 10; no update of the action model
on a failing step) is updated on one transition per learner (Eq. 15-18), in two layouts:

- learners-first: the library's own ``ADHDP.update`` (today's code, features ``(N, 81)``, weights
  ``(N, 162)``), called as the compiled step calls it;
- learners-last: the same arithmetic written here with the learner axis last in every logical shape
  (``x (4, N)``, features ``(81, N)``, ``Wc (162, N)``, ``Wa (2, N)``), gradients by ``torch.func.grad``
  as the library takes them, and the library's ``_sgd`` rules (held weights of a diverged learner,
  the finite check, the action model held on a failing step).

Only the update is timed (no plant step, exploration or restart: those are the same element-wise work
in either layout). Each layout is checked against the library's eager ``ADHDP.update`` on random
transitions (the cart-pole's own step gives ``x_next``), then timed with ``torch.compile(fullgraph=True)``
at each ``N``: warm-up, then the median over repeats of about 1 s each, float32, one thread. Learner
steps per second = ``N`` x updates per second. Run from the checkout's root::

    python scripts/bench/layout_probe.py
    python scripts/bench/layout_probe.py --sizes 4096 --repeats 3

Measured 2026-12-24 (2 cores, one thread, load about 0.6-0.9, torch 2.13 CPU): learners-last/first
1.31x at N=1 (call overhead only), 0.70x at 4096 (0.53x-0.80x over three runs), 0.78x at 65,536; the
blocked layout 1.22x, 0.74x, 1.06x. Inductor does vectorize the learners-last loops over learners
(16 learners a vector, no masked tail), but a pointwise op on ``(162, N)`` (loop: features outer) and a
reduction over the features (loop: learners outer, features inner) get different loop orders and do
not fuse, so the SGD step, the finite check, the ``where`` and the next ``J`` are each one more pass
over a ``(162, N)`` array; learners-first fuses them per learner row.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

if __package__ in (None, ""):  # run as a file: the checkout's root, so that the package imports
    sys.path[0] = str(Path(__file__).resolve().parents[2])

import torch
from torch.func import grad

from slvsc_torch.control.actor import SurfaceActor
from slvsc_torch.control.controller import SelfLearningController
from slvsc_torch.control.critic import RBFCritic
from slvsc_torch.control.output_map import OutputMap
from slvsc_torch.learning.adhdp import ADHDP, transition_cost
from slvsc_torch.plants.cartpole import CartPole

DTYPE = torch.float32


def default_rule(n: int) -> ADHDP:
    """The default model for ``n`` learners (conf defaults: critic=rbf, actor=surface, cart-pole)."""
    plant = CartPole()
    c0, delta = plant.tuned_surface
    critic, actor = RBFCritic(n, dim=2), SurfaceActor(n, dim=2)
    ctrl = SelfLearningController(critic, actor, OutputMap(list(plant.input_limits)), c0, list(delta))
    return ADHDP(ctrl.to(dtype=DTYPE), plant, dtype=DTYPE)


def random_inputs(rule: ADHDP, n: int, seed: int) -> dict[str, torch.Tensor]:
    """Random transitions near the learning region, and random weights, learners first."""
    g = torch.Generator().manual_seed(seed)
    scale = torch.tensor([0.2, 2.0, 2.0, 2.0], dtype=DTYPE)
    x = (2 * torch.rand(n, 4, generator=g, dtype=DTYPE) - 1) * scale
    F = rule.plant.force_mag
    u = torch.where(torch.rand(n, 1, generator=g) < 0.5, F, -F).to(DTYPE)
    x_next = rule.plant.step(x, u)
    failed = torch.rand(n, generator=g) < 0.1
    _, U_next = transition_cost(x_next, rule.controller.c0, rule.controller.delta)
    U_next = torch.where(failed, torch.ones_like(U_next), U_next)
    Wc = 0.1 * torch.randn(n, 162, generator=g, dtype=DTYPE)
    Wa = 0.1 * torch.randn(n, 1, 2, generator=g, dtype=DTYPE)
    diverged = torch.rand(n, generator=g) < 0.01
    return {"x": x, "u": u, "x_next": x_next, "U_next": U_next, "failed": failed, "Wc": Wc, "Wa": Wa,
            "diverged": diverged}  # fmt: skip


# --- learners-first: the library's own update ------------------------------------------------------
def first_update(rule: ADHDP, hyper: dict):
    def update(x, u, x_next, U_next, failed, Wc, Wa, diverged):
        state = {"params": {"critic": {"W": Wc}, "actor": {"W": Wa}}, "diverged": diverged, "hyper": hyper}
        out = rule.update(state, x, u, x_next, U_next, failed)
        st = out["stats"]
        p = out["params"]
        return p["critic"]["W"], p["actor"]["W"], out["diverged"], st["J"], st["e_c"], st["e_a"]

    return update


# --- learners-last: the same arithmetic, the learner axis last --------------------------------------
def last_update(rule: ADHDP, hyper: dict):
    ctrl = rule.controller
    grid = ctrl.critic.features
    coords = grid.coords.to(DTYPE)  # (2, 81)
    c0x, c0y = coords[0].unsqueeze(-1), coords[1].unsqueeze(-1)  # (81, 1): broadcast over learners
    span, inv = grid.span, grid.inv_two_sigma2
    c0 = float(ctrl.c0)
    delta = ctrl.delta.to(DTYPE).unsqueeze(-1)  # (2, 1)
    F = float(ctrl.output_map.limits[0])
    gamma = hyper["gamma"].to(DTYPE)
    lr_c, lr_a = hyper["lr_critic"].to(DTYPE), hyper["lr_actor"].to(DTYPE)
    cost = hyper["failure_cost"].to(DTYPE)

    # every tensor is (*blocks, rows, B): the rows (states, features, weights) on axis -2, the
    # learners of a block on the last axis; a per-learner scalar is (*blocks, B)
    def observe(x):  # (4, N) -> z (2, N)
        return (c0 * x[..., :2, :] + x[..., 2:, :]) / delta

    def J(z, u_over_F, Wc):  # z (2, N), u/F (N,), Wc (162, N) -> (N,)
        z = z.clamp(-span, span)
        d2 = (z[..., 0:1, :] - c0x) ** 2 + (z[..., 1:2, :] - c0y) ** 2  # (81, N)
        psi = torch.exp(-d2 * inv)
        phi = torch.cat((psi, psi * u_over_F.unsqueeze(-2)), dim=-2)  # (162, N)
        return (phi * Wc).sum(-2)

    def pre_action(z, Wa):  # Wa (2, N) -> v (N,)
        return (z * Wa).sum(-2)

    def hard(v):
        return torch.where(v >= 0, F, -F)

    def sgd(p, g, diverged, hold=None):
        keep = (~diverged).to(DTYPE).unsqueeze(-2)
        new = p - lr_c * g * keep if hold is None else p - lr_a * g * keep
        finite = new.isfinite().all(-2)
        if hold is not None:
            finite = finite | hold
        diverged = diverged | ~finite
        frozen = diverged if hold is None else diverged | hold
        return torch.where(frozen.unsqueeze(-2), p, new), diverged

    def critic_loss(Wc, z, u, z_next, u_next, U_next, failed):
        J_next = J(z_next, u_next / F, Wc.detach())
        target = torch.where(failed, cost, U_next + gamma * J_next).detach()
        Jx = J(z, u / F, Wc)
        e_c = Jx - target
        return 0.5 * (e_c**2).sum(), (Jx.detach(), e_c.detach())

    def actor_loss(Wa, Wc, z):
        v = pre_action(z, Wa)
        soft = F * torch.tanh(v)
        u = hard(v).detach() + soft - soft.detach()
        J_a = J(z, u / F, Wc)
        return (0.5 * J_a**2).sum(), J_a.detach()

    def update(x, u, x_next, U_next, failed, Wc, Wa, diverged):
        """x, x_next (4, N); u (N,); U_next, failed, diverged (N,); Wc (162, N); Wa (2, N)."""
        z, z_next = observe(x), observe(x_next)
        with torch.no_grad():
            u_next = hard(pre_action(z_next, Wa))
        g_c, (Jx, e_c) = grad(critic_loss, has_aux=True)(Wc, z, u, z_next, u_next, U_next, failed)
        Wc, diverged = sgd(Wc, g_c, diverged)
        g_a, e_a = grad(actor_loss, has_aux=True)(Wa, Wc, z)
        Wa, diverged = sgd(Wa, g_a, diverged, hold=failed)
        return Wc, Wa, diverged, Jx, e_c, e_a

    return update


def to_last(inp: dict[str, torch.Tensor], block: int | None = None) -> tuple:
    """The learners-first inputs in the learners-last layout (contiguous: the layout is logical).
    ``block=None``: rows-first ``(rows, N)``; ``block=B``: blocked ``(N/B, rows, B)``."""
    n = inp["x"].shape[0]
    b = n if block is None else min(block, n)
    lead = () if block is None else (n // b,)

    def rows(t):  # (N, rows) -> (rows, N) or (N/B, rows, B)
        t = t.reshape(n // b, b, -1).transpose(1, 2).contiguous()
        return t[0] if block is None else t

    def scal(t):  # (N,) -> (N,) or (N/B, B)
        return t.reshape(*lead, b).contiguous()

    x, x_next, Wc, Wa = (rows(inp[k]) for k in ("x", "x_next", "Wc", "Wa"))
    u, U_next, failed, diverged = (scal(inp[k]) for k in ("u", "U_next", "failed", "diverged"))
    return x, u, x_next, U_next, failed, Wc, Wa, diverged


def to_first_out(out: tuple) -> tuple:
    """Back to learners first, from either learners-last layout."""
    Wc, Wa, diverged, J, e_c, e_a = out
    r = lambda t: t.transpose(-1, -2).reshape(-1, t.shape[-2])  # noqa: E731
    f = lambda t: t.reshape(-1)  # noqa: E731
    return r(Wc), r(Wa).unsqueeze(1), f(diverged), f(J), f(e_c), f(e_a)


def args_first(inp):
    return tuple(inp[k] for k in ("x", "u", "x_next", "U_next", "failed", "Wc", "Wa", "diverged"))


def compare(name: str, ref: tuple, got: tuple) -> bool:
    names = ("Wc", "Wa", "diverged", "J", "e_c", "e_a")
    ok, worst = True, []
    for k, a, b in zip(names, ref, got, strict=True):
        if a.dtype == torch.bool:
            same = bool((a == b).all())
            ok &= same
            worst.append(f"{k} {'equal' if same else 'DIFFER'}")
            continue
        bits = bool(torch.equal(a, b))
        close = torch.allclose(a, b, rtol=1e-5, atol=1e-6)
        ok &= close
        d = (a - b).abs().max().item()
        worst.append(f"{k} {'bits' if bits else f'max|d|={d:.1e}'}{'' if close else ' NOT CLOSE'}")
    print(f"  {name}: {'ok' if ok else 'FAIL'} ({', '.join(worst)})")
    return ok


def check(n: int, seed: int, block: int) -> bool:
    rule = default_rule(n)
    hyper = rule.init_state()["hyper"]
    inp = random_inputs(rule, n, seed)
    ref = first_update(rule, hyper)(*args_first(inp))  # the library, eager
    last = last_update(rule, hyper)
    ok = True
    for name, blk in (("learners-last", None), (f"blocked (N/{block}, rows, {block})", block)):
        ok &= compare(f"N={n} {name} eager vs library eager", ref, to_first_out(last(*to_last(inp, blk))))
        compiled = torch.compile(last, fullgraph=True, dynamic=False)
        ok &= compare(
            f"N={n} {name} compiled vs library eager", ref, to_first_out(compiled(*to_last(inp, blk)))
        )
    ok &= compare(
        f"N={n} library compiled vs library eager",
        ref,
        torch.compile(first_update(rule, hyper), fullgraph=True, dynamic=False)(*args_first(inp)),
    )
    return ok


def rate(fn, args: tuple, n: int, repeats: int, seconds: float) -> float:
    """Learner steps/s: the weights fed back each call; median over ``repeats`` of ~``seconds`` each."""
    x, u, x_next, U_next, failed, Wc, Wa, diverged = args

    def run(k):
        nonlocal Wc, Wa, diverged
        for _ in range(k):
            Wc, Wa, diverged, *_ = fn(x, u, x_next, U_next, failed, Wc, Wa, diverged)

    run(3)  # warm-up (the compile happened before)
    t0, k = time.perf_counter(), 1
    while time.perf_counter() - t0 < 0.2:
        run(k)
        k *= 2
    per = (time.perf_counter() - t0) / (2 * k - 1)
    k = max(1, int(seconds / per))
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run(k)
        rates.append(n * k / (time.perf_counter() - t0))
    return statistics.median(rates)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 4096, 65536])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--block", type=int, default=64, help="learners per block of the blocked layout")
    ap.add_argument("--no-check", action="store_true")
    a = ap.parse_args()
    torch.set_num_threads(1)
    torch._dynamo.config.cache_size_limit = 64
    load0 = os.getloadavg()
    print(f"torch {torch.__version__}, {torch.get_num_threads()} thread, float32, load at start "
          f"{'/'.join(f'{v:.2f}' for v in load0)}")  # fmt: skip
    if not a.no_check:
        print("check against the library's ADHDP.update (random transitions, random weights):")
        ok = all(check(n, seed, a.block) for n, seed in ((1, 100), (37, 101), (4096, 102)))
        if not ok:
            print("  CHECK FAILED")
    rows = []
    for n in a.sizes:
        rule = default_rule(n)
        hyper = rule.init_state()["hyper"]
        inp = random_inputs(rule, n, 100)
        inp["diverged"] = torch.zeros_like(inp["diverged"])
        first = torch.compile(first_update(rule, hyper), fullgraph=True, dynamic=False)
        last = torch.compile(last_update(rule, hyper), fullgraph=True, dynamic=False)
        blocked = torch.compile(last_update(rule, hyper), fullgraph=True, dynamic=False)
        r_first = rate(first, args_first(inp), n, a.repeats, a.seconds)
        r_last = rate(last, to_last(inp), n, a.repeats, a.seconds)
        r_block = rate(blocked, to_last(inp, a.block), n, a.repeats, a.seconds)
        rows.append((n, r_first, r_last, r_block))
        print(f"  N={n}: first {r_first:.4g}/s, last {r_last:.4g}/s, blocked {r_block:.4g}/s")
    load1 = os.getloadavg()
    print()
    print(f"| N | learners-first (library) | learners-last (rows, N) | last/first "
          f"| blocked (N/{a.block}, rows, {a.block}) | blocked/first |")  # fmt: skip
    print("|---:|---:|---:|---:|---:|---:|")
    for n, rf, rl, rb in rows:
        print(f"| {n} | {rf / 1e6:.3f} M | {rl / 1e6:.3f} M | {rl / rf:.2f}x "
              f"| {rb / 1e6:.3f} M | {rb / rf:.2f}x |")  # fmt: skip
    print("learner steps/s (N x updates/s), median of repeats; "
          f"load average at start {'/'.join(f'{v:.2f}' for v in load0)}, "
          f"at end {'/'.join(f'{v:.2f}' for v in load1)}")  # fmt: skip


if __name__ == "__main__":
    main()
