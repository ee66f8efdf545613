"""Why learners fail: fixed sliding-mode laws through the protocol, and the learned cart-loop sign.

python scripts/diagnose.py fixed [--a A,A,...] [OVERRIDE ...]  # u = F sign(s1 + a s2) for several a
python scripts/diagnose.py checkpoint PATH [--edges E,E,...]  # surface action models: success by w2/w1
python scripts/diagnose.py learning [OVERRIDE ...]  # what the failing learners saw while learning
                                                  # (Hydra overrides, as train.py's: critic=mlp seed=3)
python scripts/diagnose.py long --seconds 3000 noise.actuator_uniform=0.1  # learning that never stops
"""

from __future__ import annotations

import argparse
import sys

import torch

from slvsc_torch.build import build_controller, build_plant, build_trainer, compose, run_evaluation, validate
from slvsc_torch.config import ConfigError, noise_of
from slvsc_torch.control.surface import sliding_surface
from slvsc_torch.io.checkpoint import CheckpointError, load_checkpoint


class FixedLaw:
    """``u = F sign(s1 + a s2)`` for every learner, shaped like a SelfLearningController for evaluate().

    ``a`` is a tensor, so that a compiled evaluation serves every value set in it (``a.fill_``)."""

    def __init__(self, n: int, c0, force: float, device: str = "cpu") -> None:
        self.n_learners, self.c0, self.force = n, c0, force
        self.device = torch.device(device)
        self.a = torch.zeros((), dtype=torch.float64, device=self.device)

    def act(self, x: torch.Tensor) -> torch.Tensor:
        s = sliding_surface(x, self.c0)
        v = s[..., 0] + self.a.to(x.dtype) * s[..., 1]
        return torch.where(v >= 0, self.force, -self.force).to(x.dtype).unsqueeze(-1)


A_VALUES = (-0.1, -0.01, 0.0, 0.005, 0.01, 0.05, 0.1, 0.3, 0.4, 0.5, 1.0)


def fixed(a_values: list[float], overrides: list[str]) -> None:
    """Each fixed law ``u = F sign(s1 + a s2)`` through the evaluation protocol of the config (Hydra
    ``overrides``: the surface, the noise, the episodes' length), every learner the same law."""
    cfg = compose(["learners=200", "seed=0", *overrides])
    plant = build_plant(cfg)
    if plant.n_coords != 2 or plant.n_inputs != 1:
        name = cfg.plant["_target_"]
        raise ConfigError(f"plant={name!r} is not allowed; `fixed` needs 2 coordinates and 1 actuator")
    print(f"c0 {cfg.surface.c0}, {cfg.eval.episodes} episodes of {cfg.eval.episode_s:g} s, noise "
          f"{noise_of(cfg).active or 'none'}\n| a | success | episodes failed |\n|---|---|---|")  # fmt: skip
    law = FixedLaw(cfg.learners, cfg.surface.c0, plant.input_limits[0], cfg.device)
    for a in a_values:
        law.a.fill_(a)
        r = run_evaluation(cfg, plant, law)
        print(f"| {a:g} | {r.success.float().mean():.3f} | {r.failed.float().mean():.3f} |", flush=True)


EDGES = (0.0, 0.005, 0.05, 0.1, 0.2, 0.3, 0.4, 0.6)  # the cart-pole's learned a spread over these


def from_checkpoint(path: str, edges: list[float]) -> None:
    """Success by the learned switching law's ``a`` (``u = F sign(s1 + a s2)``, as ``fixed``), binned
    at ``edges`` (increasing, from 0), and by the cart-loop sign."""
    data = load_checkpoint(path)
    cfg = validate(data["config"])
    if not _surface(cfg):
        raise CheckpointError(
            f"checkpoint={path!r} has actor.model={cfg.actor.model!r}; this needs SurfaceActor"
        )
    plant = build_plant(cfg)
    ctrl = build_controller(cfg, plant, init=False)
    ctrl.load_state_dict(data["controller"])
    r = run_evaluation(cfg, plant, ctrl)
    W = ctrl.actor.W.detach()[:, 0]  # the one actuator's switching law
    ratio = W[:, 1] / W[:, 0]
    right = (W[:, 0] > 0) & (ratio > 0)
    print("| cart-loop sign (w1 > 0 and w2/w1 > 0) | learners | success |\n|---|---|---|")
    for name, mask in (("right", right), ("wrong", ~right)):
        print(f"| {name} | {int(mask.sum())} | {_rate(r.success, mask)} |")
    # u = F sign(w1 s1/delta1 + w2 s2/delta2) is the fixed law of `fixed` with a = (w2/w1) delta1/delta2
    scale = float(cfg.surface.delta[0] / cfg.surface.delta[1])
    edges = [*edges, float("inf")]
    print("\n| learned a = (w2/w1) delta1/delta2 (w1 > 0) | learners | success |\n|---|---|---|")
    a = ratio * scale
    rows = [("w1 <= 0", W[:, 0] <= 0), ("a < 0", (W[:, 0] > 0) & (a < 0))]
    rows += [
        (f"[{lo:g}, {hi:g})", (W[:, 0] > 0) & (a >= lo) & (a < hi))
        for lo, hi in zip(edges[:-1], edges[1:], strict=True)
    ]
    for name, mask in rows:
        print(f"| {name} | {int(mask.sum())} | {_rate(r.success, mask)} |")


def learning(overrides: list[str]) -> None:
    """Learn with the default config (plus Hydra ``overrides``, groups included), recording per learner
    the steps with cost (U = 1) and failures, and how far the learned cart-loop gain moved after 2 s."""
    from slvsc_torch.build import use_compile

    cfg = compose(overrides)
    if not _surface(cfg):
        raise ConfigError(f"actor.model={cfg.actor.model!r} is not allowed here; this needs SurfaceActor")
    plant = build_plant(cfg)
    ctrl = build_controller(cfg, plant)
    n_steps = int(round(cfg.learn_s / plant.tau))
    trainer = build_trainer(cfg, plant, ctrl, compile=use_compile(cfg, cfg.learners * n_steps))
    scale = float(cfg.surface.delta[0] / cfg.surface.delta[1])
    early = int(round(2.0 / plant.tau))
    cost_steps = torch.zeros(cfg.learners)
    late_cost = torch.zeros(cfg.learners)
    a_early = None
    for k in range(n_steps):
        rec = trainer.learn_step(record=True)
        costly = (rec["U"] > 0).float()
        cost_steps += costly
        if k >= early:
            late_cost += costly
        if k + 1 == early:
            W = trainer.state["params"]["actor"]["W"][:, 0]
            a_early = W[:, 1] / W[:, 0] * scale
    trainer.write_back()
    r = run_evaluation(cfg, plant, ctrl)
    W = ctrl.actor.W.detach()[:, 0]
    a = W[:, 1] / W[:, 0] * scale
    moved = (a - a_early).abs() if a_early is not None else torch.full_like(a, float("nan"))
    print(
        "| learned a (w1 > 0) | learners | success | failures while learning (mean) | steps with cost "
        "(median) | no cost after 2 s | median abs(a - a at 2 s) |\n|---|---|---|---|---|---|---|"
    )
    rows = [
        ("w1 <= 0", W[:, 0] <= 0),
        ("a < 0.005", (W[:, 0] > 0) & (a < 0.005)),
        ("[0.005, 0.4)", (W[:, 0] > 0) & (a >= 0.005) & (a < 0.4)),
        (">= 0.4", (W[:, 0] > 0) & (a >= 0.4)),
    ]
    for name, m in rows:
        if not m.any():
            print(f"| {name} | 0 | - | - | - | - | - |")
            continue
        print(
            f"| {name} | {int(m.sum())} | {_rate(r.success, m)} | {trainer.failures[m].float().mean():.2f} "
            f"| {cost_steps[m].median():.0f} | {int((late_cost[m] == 0).sum())} | {moved[m].median():.3f} |"
        )
    print(f"\nsuccess {r.success.float().mean():.3f} over {cfg.learners} learners, seed {cfg.seed}")


def long_run(seconds: float, window: float, overrides: list[str]) -> None:
    """Learners that keep learning and restarting (the trials protocol without its stop), for
    ``seconds`` of plant time: per ``window``, the failures per learner by the limit crossed and the
    mean |weight| of each model (do the weights settle?). Compiled unless ``compile=`` says otherwise:
    the run is long, and ``compile=auto`` runs a shape's first run eagerly."""
    from slvsc_torch.build import use_compile

    cfg = compose(["compile=always", *overrides])
    plant = build_plant(cfg)
    ctrl = build_controller(cfg, plant)
    n_steps, per = int(round(seconds / plant.tau)), int(round(window / plant.tau))
    if n_steps < 1 or per < 1:
        raise ConfigError(f"--seconds {seconds} and --window {window} must each be at least one step")
    trainer = build_trainer(cfg, plant, ctrl, compile=use_compile(cfg, cfg.learners * n_steps))
    limits = plant.failure_limits_tensor(trainer.x)
    names = [*plant.state_names, "non-finite"]
    print(f"| plant time (s) | failures per learner | by limit crossed ({', '.join(names)}) "
          "| mean abs critic weight | mean abs action weight |\n|---|---|---|---|---|")  # fmt: skip
    crossed = torch.zeros(len(names))
    seen = 0
    for k in range(1, n_steps + 1):
        rec = trainer.learn_step(record=True)
        if rec["failed"].any():
            x = rec["x"][rec["failed"]]
            crossed[:-1] += (x.abs() > limits).sum(0).to(crossed)
            crossed[-1] += (~x.isfinite().all(-1)).sum().to(crossed)
        if k % per == 0 or k == n_steps:
            total = int(trainer.failures.sum())
            w = [_mean_abs(trainer.state["params"][m]) for m in ("critic", "actor")]
            by = ", ".join(f"{v:.2f}" for v in (crossed / cfg.learners).tolist())
            rate = (total - seen) / cfg.learners
            print(f"| {k * plant.tau:.0f} | {rate:.2f} | {by} | {w[0]:.3f} | {w[1]:.3f} |", flush=True)
            seen = total
            crossed.zero_()


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed; give numbers, comma-separated") from None


def _mean_abs(params: dict) -> float:
    if not params:
        return float("nan")
    return torch.cat([p.abs().reshape(-1) for p in params.values()]).mean().item()


def _surface(cfg) -> bool:
    return cfg.actor.model is not None and cfg.actor.model["_target_"].endswith(".SurfaceActor")


def _rate(success: torch.Tensor, mask: torch.Tensor) -> str:
    return f"{success[mask].float().mean().item():.3f}" if mask.any() else "-"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    f = sub.add_parser("fixed")
    f.add_argument("--a", type=_floats, default=list(A_VALUES), help="the laws' a, comma-separated")
    f.add_argument("overrides", nargs="*", help="Hydra overrides (e.g. eval.episode_s=12000)")
    c = sub.add_parser("checkpoint")
    c.add_argument("path")
    c.add_argument("--edges", type=_floats, default=list(EDGES), help="bins of a, comma-separated")
    e = sub.add_parser("learning")
    e.add_argument("overrides", nargs="*", help="Hydra overrides (e.g. seed=100 critic=mlp)")
    g = sub.add_parser("long")
    g.add_argument("--seconds", type=float, default=3000.0, help="plant time of learning")
    g.add_argument("--window", type=float, default=200.0, help="plant time per printed row")
    g.add_argument("overrides", nargs="*", help="Hydra overrides (e.g. noise.actuator_uniform=0.1)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    try:
        if args.what == "fixed":
            fixed(args.a, args.overrides)
        elif args.what == "checkpoint":
            e = args.edges
            if not e or e[0] < 0 or any(b <= a for a, b in zip(e, e[1:], strict=False)):
                raise ConfigError(f"--edges {e} is not allowed; give increasing numbers from 0")
            from_checkpoint(args.path, e)
        elif args.what == "long":
            long_run(args.seconds, args.window, args.overrides)
        else:
            learning(args.overrides)
    except (CheckpointError, ConfigError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
