"""Reference numbers of the autograd engine of commit 6aaab76 (Trainer + ADHDP), for tests/test_engine.py.

Run once, in a checkout of that commit: `python gen_engine_reference.py engine_reference_6aaab76.pt`. It uses
that commit's API (build_critic, the old Trainer), so it does not run against this tree; kept as the record
of how the pinned numbers were made.
"""

import math
import sys

import torch

sys.path.insert(0, ".")  # the checkout of commit 6aaab76
from slvsc_torch.control import OutputMap, SelfLearningController, build_actor, build_critic
from slvsc_torch.learning.adhdp import ADHDP, ADHDPSettings
from slvsc_torch.learning.trainer import Trainer
from slvsc_torch.plants import CartPole

CASES = {
    "linear-surface": dict(critic="linear", actor="surface"),
    "linear-linear": dict(critic="linear", actor="linear"),
    "raw-raw": dict(critic="raw", actor="raw"),
    "mlp-mlp": dict(critic="mlp", actor="mlp"),
    "mlp-surface": dict(critic="mlp", actor="surface"),
    "linear-mlp": dict(critic="linear", actor="mlp"),
    "linear_xu-surface": dict(critic="linear_xu", actor="surface"),
    "quadratic-surface": dict(critic="quadratic", actor="surface"),
    "linear-greedy": dict(critic="linear", actor="greedy"),
    "residual-cycles": dict(
        critic="linear", actor="surface", bellman="residual", critic_cycles=2, actor_cycles=3
    ),
    "replay": dict(critic="linear", actor="surface", replay=20, replay_batch=6),
    "rls": dict(critic="linear", actor="surface", critic_rule="rls", rls_p0=2.0, rls_forget=0.99),
    "actor-loss-J-explore": dict(critic="mlp", actor="mlp", actor_loss="J", explore=0.2),
    "hold-on-failure-no-cost": dict(
        critic="linear", actor="linear", actor_on_failure=False, failure_cost=None
    ),
    "tanh-output": dict(critic="linear", actor="surface", output="tanh"),
    "identity-gradient": dict(critic="linear", actor="linear", gradient="identity", lr_actor=0.3),
}
N, STEPS, SEED = 6, 60, 3
HALF = [0.15, 0.5, 0.3, 0.5]
LIMITS = [math.radians(12), 2.4, math.inf, math.inf]
out = {}
for name, kw in CASES.items():
    kw = dict(kw)
    critic, actor = kw.pop("critic"), kw.pop("actor")
    output, gradient, explore = (
        kw.pop("output", "bang_bang"),
        kw.pop("gradient", "tanh"),
        kw.pop("explore", 0.0),
    )
    kw.setdefault("failure_cost", 10.0)
    c = build_critic(critic, N, 2, centers=5, span=2.5, hidden=4)
    a = build_actor(actor, N, 2, centers=5, span=2.5, hidden=4)
    ids = torch.arange(N)
    c.init_parameters(SEED, ids, 100, 0.1)
    if a is not None:
        a.init_parameters(SEED, ids, 200, 0.1)
    ctrl = SelfLearningController(c, a, OutputMap(10.0, output, gradient), 10.0, [2.0, 12.0]).double()
    t = Trainer(
        CartPole(),
        ctrl,
        ADHDP(ctrl, ADHDPSettings(replay_seed=SEED, **kw)),
        SEED,
        HALF,
        LIMITS,
        dtype=torch.float64,
        explore=explore,
    )
    rec = {k: [] for k in ("J", "e_c", "e_a", "failed", "U")}
    for _ in range(STEPS):
        r = t.learn_step(record=True)
        for k in rec:
            rec[k].append(r[k])
    out[name] = {
        "x": t.x,
        "failures": t.failures,
        "diverged": t.adhdp.diverged,
        "weights": {k: v for k, v in ctrl.state_dict().items() if k != "delta"},
        **{k: torch.stack(v) for k, v in rec.items()},
    }
    print(
        name, int(t.failures.sum()), [round(float(v.abs().sum()), 4) for v in out[name]["weights"].values()]
    )
torch.save(out, sys.argv[1])
