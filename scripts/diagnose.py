"""Why learners fail: fixed sliding-mode laws through the protocol, and the learned cart-loop sign.

python scripts/diagnose.py fixed                 # u = F sign(s1 + a s2) for several a
python scripts/diagnose.py checkpoint PATH       # surface action models: success by sign of w2/w1
"""

from __future__ import annotations

import argparse
import sys

import torch

from slvsc_torch.build import build_controller, build_plant, run_evaluation
from slvsc_torch.config import Config, validate
from slvsc_torch.io.checkpoint import CheckpointError, load_checkpoint


class FixedLaw:
    """``u = F sign(s1 + a s2)`` for every learner, shaped like a SelfLearningController for evaluate()."""

    def __init__(self, n: int, a: float, c0: float, delta, force: float) -> None:
        self.n_learners, self.a, self.c0, self.force = n, a, c0, force
        self.delta = torch.tensor(delta)

    def act(self, x: torch.Tensor) -> torch.Tensor:
        s = self.c0 * x[..., :2] + x[..., 2:]
        v = s[..., 0] + self.a * s[..., 1]
        return torch.where(v >= 0, self.force, -self.force).to(x.dtype).unsqueeze(-1)


def fixed(learners: int, seed: int) -> None:
    cfg = Config(learners=learners, seed=seed)
    plant = build_plant(cfg)
    print("| a | success | episodes failed |\n|---|---|---|")
    for a in (-0.1, -0.01, 0.0, 0.005, 0.01, 0.05, 0.1, 0.3, 0.4, 0.5, 1.0):
        law = FixedLaw(learners, a, cfg.surface.c0, cfg.surface.delta, cfg.plant.force_mag)
        r = run_evaluation(cfg, plant, law)
        print(f"| {a} | {r.success.float().mean():.3f} | {r.failed.float().mean():.3f} |")


def from_checkpoint(path: str) -> None:
    data = load_checkpoint(path)
    cfg = validate(data["config"])
    if cfg.actor.name != "surface":
        raise CheckpointError(f"checkpoint={path!r} has actor.name={cfg.actor.name!r}; this needs 'surface'")
    ctrl = build_controller(cfg, init=False)
    ctrl.load_state_dict(data["trainer"]["controller"])
    r = run_evaluation(cfg, build_plant(cfg), ctrl)
    W = ctrl.actor.W.detach()
    ratio = W[:, 1] / W[:, 0]
    right = (W[:, 0] > 0) & (ratio > 0)
    print("| cart-loop sign (w1 > 0 and w2/w1 > 0) | learners | success |\n|---|---|---|")
    for name, mask in (("right", right), ("wrong", ~right)):
        print(f"| {name} | {int(mask.sum())} | {_rate(r.success, mask)} |")
    # u = F sign(w1 s1/delta1 + w2 s2/delta2) is the fixed law of `fixed` with a = (w2/w1) delta1/delta2
    scale = float(cfg.surface.delta[0] / cfg.surface.delta[1])
    edges = [0.0, 0.005, 0.05, 0.1, 0.2, 0.3, 0.4, 0.6, float("inf")]
    print("\n| learned a = (w2/w1) delta1/delta2 (w1 > 0) | learners | success |\n|---|---|---|")
    a = ratio * scale
    rows = [("w1 <= 0", W[:, 0] <= 0), ("a < 0", (W[:, 0] > 0) & (a < 0))]
    rows += [
        (f"[{lo:g}, {hi:g})", (W[:, 0] > 0) & (a >= lo) & (a < hi))
        for lo, hi in zip(edges[:-1], edges[1:], strict=True)
    ]
    for name, mask in rows:
        print(f"| {name} | {int(mask.sum())} | {_rate(r.success, mask)} |")


def _rate(success: torch.Tensor, mask: torch.Tensor) -> str:
    return f"{success[mask].float().mean().item():.3f}" if mask.any() else "-"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    f = sub.add_parser("fixed")
    f.add_argument("--learners", type=int, default=200)
    f.add_argument("--seed", type=int, default=0)
    c = sub.add_parser("checkpoint")
    c.add_argument("path")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    try:
        fixed(args.learners, args.seed) if args.what == "fixed" else from_checkpoint(args.path)
    except CheckpointError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
