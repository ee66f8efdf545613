"""Learner steps per second of online learning (one step = plant step + critic update + actor update).

Four implementations of the same step, at each number of learners:

(a) plain: one learner at a time, one step at a time, torch.nn modules of the same models, autograd
    (``loss.backward()``) and ``torch.optim.SGD``; written out plainly below (no batching, no fusion);
(b) batched autograd: ``slvsc_torch.learning.Trainer.learn_step`` (all learners in one tensor program);
(c) fused eager: ``slvsc_torch.learning.fused.FusedTrainer`` (closed-form gradients, no autograd);
(d) fused compiled: the same step ``torch.compile``'d whole (``fullgraph=True``, ``dynamic=False``),
    one step per call, and ``--unroll`` steps per call (row "unrolled"; each still exactly one step).

The models are those of the default config (``slvsc_torch.config.Config``) unless ``--critic`` /
``--actor`` say otherwise. Rates are medians over repeats after a warm-up; the compile time of (d) is
reported separately. (a) loops over learners, so its rate does not depend on how many there are; it
is measured on at most ``--plain-learners`` of them.

    python scripts/bench_learn.py                  # the full table
    python scripts/bench_learn.py --quick          # fewer repeats, learners 1, 256, 4096
    python scripts/bench_learn.py --memory         # peak RSS after 30 s and 300 s of learning
"""

from __future__ import annotations

import os
import sys
import tempfile

if "--warm-cache" not in sys.argv:  # compile times from cold: inductor's caches in a fresh folder
    os.environ["TORCHINDUCTOR_CACHE_DIR"] = tempfile.mkdtemp(prefix="bench_learn_inductor_")

import argparse
import math
import resource
import statistics
import subprocess
import time
from pathlib import Path

import torch
from torch import nn

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from slvsc_torch.build import build_controller, build_plant, build_trainer  # noqa: E402
from slvsc_torch.config import Config  # noqa: E402
from slvsc_torch.learning.fused import FusedTrainer  # noqa: E402

IMPLEMENTATIONS = {
    "a": "(a) plain per-learner autograd",
    "b": "(b) batched autograd Trainer",
    "c": "(c) fused eager",
    "d": "(d) fused compiled",
    "e": "(d) fused compiled, --unroll steps/call",
}


# --- (a) the plain reference: one learner, torch.nn, autograd -------------------------------------
class RBF(nn.Module):
    """Gaussian radial basis functions on a ``centers x centers`` grid over ``z = s / delta``."""

    def __init__(self, centers: int, span: float) -> None:
        super().__init__()
        self.span = span
        self.register_buffer("grid", torch.linspace(-span, span, centers))
        self.inv_two_sigma2 = 1.0 / (2.0 * (2.0 * span / (centers - 1)) ** 2)

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        g = torch.exp(
            -((z.clamp(-self.span, self.span).unsqueeze(-1) - self.grid) ** 2) * self.inv_two_sigma2
        )
        return (g[0].unsqueeze(-1) * g[1].unsqueeze(-2)).flatten()


class PlainCritic(nn.Module):
    def __init__(self, name: str, cfg: Config) -> None:
        super().__init__()
        c = cfg.critic
        self.name = name
        if name == "linear":  # J = W . [psi(z), psi(z) u/F]
            self.rbf = RBF(c.centers, c.span)
            self.out = nn.Linear(2 * c.centers**2, 1, bias=False)
        elif name == "raw":  # J = W . [x, u/F, 1]
            self.out = nn.Linear(6, 1, bias=False)
        elif name == "mlp":  # J = w2 . tanh(W1 (z, u/F) + b1) + b2
            self.out = nn.Sequential(nn.Linear(3, c.hidden), nn.Tanh(), nn.Linear(c.hidden, 1))
        else:
            raise SystemExit(f"--critic {name!r}: the plain reference has linear, raw and mlp")
        for p in self.parameters():
            nn.init.normal_(p, std=c.init_std)

    def forward(self, x: torch.Tensor, z: torch.Tensor, un: torch.Tensor) -> torch.Tensor:
        if self.name == "linear":
            psi = self.rbf(z)
            return self.out(torch.cat((psi, psi * un))).squeeze(-1)
        if self.name == "raw":
            return self.out(torch.cat((x, un, torch.ones_like(un)))).squeeze(-1)
        return self.out(torch.cat((z, un))).squeeze(-1)


class PlainActor(nn.Module):
    def __init__(self, name: str, cfg: Config) -> None:
        super().__init__()
        a = cfg.actor
        self.name = name
        if name == "linear":  # v = W . psi(z)
            self.rbf = RBF(a.centers, a.span)
            self.out = nn.Linear(a.centers**2, 1, bias=False)
        elif name == "surface":  # v = W . z
            self.out = nn.Linear(2, 1, bias=False)
        elif name == "raw":  # v = W . [x, 1]
            self.out = nn.Linear(5, 1, bias=False)
        elif name == "mlp":
            self.out = nn.Sequential(nn.Linear(2, a.hidden), nn.Tanh(), nn.Linear(a.hidden, 1))
        else:
            raise SystemExit(
                f"--actor {name!r}: the plain reference has linear, surface, raw, mlp and greedy"
            )
        for p in self.parameters():
            nn.init.normal_(p, std=a.init_std)

    def forward(self, x: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        if self.name == "linear":
            return self.out(self.rbf(z)).squeeze(-1)
        if self.name == "raw":
            return self.out(torch.cat((x, torch.ones_like(x[:1])))).squeeze(-1)
        return self.out(z).squeeze(-1)


class PlainLearner:
    """One learner of Section 4.2 written the ordinary way: modules, a loss, ``backward``, SGD."""

    def __init__(self, cfg: Config, plant) -> None:
        self.cfg, self.plant = cfg, plant
        self.F = cfg.plant.force_mag
        self.delta = torch.tensor(cfg.surface.delta)
        self.limits = torch.tensor([math.inf if v is None else v for v in cfg.failure.limits])
        self.half_width = torch.tensor(cfg.init.half_width)
        self.critic = PlainCritic(cfg.critic.name, cfg)
        self.actor = None if cfg.actor.name == "greedy" else PlainActor(cfg.actor.name, cfg)
        self.opt_c = torch.optim.SGD(self.critic.parameters(), lr=cfg.lr_critic)
        self.opt_a = None if self.actor is None else torch.optim.SGD(self.actor.parameters(), lr=cfg.lr_actor)
        self.x = self.restart()

    def restart(self) -> torch.Tensor:
        return (2 * torch.rand(4) - 1) * self.half_width

    def z(self, x):
        return (self.cfg.surface.c0 * x[:2] + x[2:]) / self.delta

    def u_of(self, v):  # the bang-bang output map, straight-through the surrogate
        hard = torch.where(v >= 0, self.F, -self.F).detach()
        soft = self.F * (torch.tanh(v) if self.cfg.actor.gradient == "tanh" else v)
        return hard + soft - soft.detach()

    @torch.no_grad()
    def act(self, x):
        z = self.z(x)
        if self.actor is None:  # greedy, Eq. (14)
            J = [self.critic(x, z, torch.full((1,), s)) for s in (-1.0, 1.0)]
            return torch.tensor([self.F if J[1] < J[0] else -self.F])
        return torch.where(self.actor(x, z) >= 0, self.F, -self.F).reshape(1)

    def step(self) -> None:
        cfg, x = self.cfg, self.x
        u = self.act(x)
        if cfg.actor.explore > 0 and torch.rand(()) < cfg.actor.explore:
            u = -u
        x_next = self.plant.step(x, u)
        failed = bool(((x_next.abs() > self.limits) | ~x_next.isfinite()).any())
        s_next = cfg.surface.c0 * x_next[:2] + x_next[2:]
        U = 1.0 if failed or bool((s_next.abs() >= self.delta).any()) else 0.0
        with torch.no_grad():  # the target of Eq. (15), held fixed
            if failed and cfg.failure.cost is not None:
                target = torch.tensor(cfg.failure.cost)
            else:
                target = U + cfg.gamma * self.critic(x_next, self.z(x_next), self.act(x_next) / self.F)
        z = self.z(x)
        e_c = self.critic(x, z, u / self.F) - target
        self.opt_c.zero_grad()
        (0.5 * e_c**2).backward()  # Eq. (16)
        self.opt_c.step()
        if self.actor is not None:  # Eq. (17)-(18)
            J_a = self.critic(x, z, self.u_of(self.actor(x, z)).reshape(1) / self.F)
            self.opt_a.zero_grad()
            (0.5 * J_a**2).backward()
            self.opt_a.step()
        self.x = self.restart() if failed else x_next


# --- the library's implementations -----------------------------------------------------------------
def config(args, learners: int) -> Config:
    cfg = Config()
    cfg.learners, cfg.device = learners, args.device
    if args.critic:
        cfg.critic.name = args.critic
    if args.actor:
        cfg.actor.name = args.actor
    cfg.check()
    return cfg


def library_trainer(args, learners: int):
    cfg = config(args, learners)
    plant = build_plant(cfg)
    return build_trainer(cfg, plant, build_controller(cfg))


def make_runner(impl: str, args, learners: int):
    """``(run(steps), compile_seconds)``: ``run`` advances every learner ``steps`` steps."""
    if impl == "a":
        cfg = config(args, 1)
        torch.manual_seed(0)
        plant = build_plant(cfg)
        learners_ = [PlainLearner(cfg, plant) for _ in range(min(learners, args.plain_learners))]

        def run(steps):
            for _ in range(steps):
                for one in learners_:
                    one.step()

        return run, None, len(learners_)
    trainer = library_trainer(args, learners)
    if impl == "b":

        def run(steps):
            for _ in range(steps):
                trainer.learn_step()

        return run, None, learners
    fused = FusedTrainer(trainer, compile=impl in "de", unroll=args.unroll if impl == "e" else 1)
    t = time.perf_counter()
    fused.learn(fused.unroll)  # compiles (d)
    compile_s = time.perf_counter() - t if impl in "de" else None
    return fused.learn, compile_s, learners


def measure(impl: str, args, learners: int) -> dict:
    run, compile_s, stepped = make_runner(impl, args, learners)
    unroll = args.unroll if impl == "e" else 1
    run(unroll)  # warm-up
    t = time.perf_counter()
    run(unroll)
    once = max(time.perf_counter() - t, 1e-6) / unroll
    steps = max(unroll, round(args.seconds / once / unroll) * unroll)
    wall, cpu = [], []
    for _ in range(args.repeats):
        t, c = time.perf_counter(), time.process_time()
        run(steps)
        wall.append((time.perf_counter() - t) / steps)
        cpu.append((time.process_time() - c) / steps)
    per_step = statistics.median(wall)
    return {
        "rate": stepped / per_step,
        "cpu_rate": stepped / statistics.median(cpu),
        "ms_per_step": per_step * 1e3 * (learners / stepped),
        "compile_s": compile_s,
        "steps": steps,
    }


def fmt_rate(r: float) -> str:
    return f"{r / 1e6:.2f} M" if r >= 1e6 else f"{r / 1e3:.1f} k" if r >= 1e3 else f"{r:.0f}"


def table(results: dict, sizes: list[int], key: str) -> list[str]:
    head = "| implementation | " + " | ".join(f"N={n}" for n in sizes) + " |"
    lines = [head, "|" + " --- |" * (len(sizes) + 1)]
    for impl, label in IMPLEMENTATIONS.items():
        cells = []
        for n in sizes:
            r = results.get((impl, n))
            if r is None:
                cells.append("-")
                continue
            base = results.get(("a", n))
            ratio = f" ({r[key] / base[key]:.0f}x)" if base and impl != "a" else ""
            cells.append(fmt_rate(r[key]) + ratio)
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines


# --- memory: peak RSS of long runs, each in a fresh process ----------------------------------------
def memory_child(args) -> None:
    trainer = library_trainer(args, args.learners_memory)
    fused = FusedTrainer(trainer, compile=True, unroll=args.unroll)
    fused.learn(args.unroll)
    after_compile = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    steps = round(args.child_seconds / trainer.plant.tau / args.unroll) * args.unroll
    t = time.perf_counter()
    fused.learn(steps)
    wall = time.perf_counter() - t
    with open("/proc/self/statm") as f:
        rss_now = int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(f"RESULT {steps} {wall:.3f} {after_compile} {peak} {rss_now}")


def memory(args) -> None:
    print(
        f"## Peak RSS, fused compiled ({args.unroll} steps/call), learners={args.learners_memory}, "
        f"threads={args.threads} (a fresh process per case)\n"
    )
    print("| learning (plant time) | steps | wall s | peak RSS after compile | peak RSS | RSS at end |")
    print("| --- | --- | --- | --- | --- | --- |")
    peaks = []
    # a first child only compiles (a cold compile's own peak would hide the learning's); the timed
    # children then load the compiled step from the cache they share
    for seconds in (0.0, 30.0, 300.0):
        cmd = [sys.executable, __file__, "--memory-child", str(seconds), "--threads", str(args.threads)]
        cmd += ["--unroll", str(args.unroll), "--warm-cache"]  # the children share this process's cache
        cmd += ["--device", args.device, "--learners-memory", str(args.learners_memory)]
        cmd += ["--critic", args.critic] if args.critic else []
        cmd += ["--actor", args.actor] if args.actor else []
        out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
        steps, wall, after, peak, now = out.split("RESULT")[1].split()
        if seconds == 0.0:
            continue
        peaks.append(int(peak))
        mib = [f"{int(v) / 1024:.0f} MiB" for v in (after, peak, now)]
        print(f"| {seconds:.0f} s | {steps} | {float(wall):.1f} | " + " | ".join(mib) + " |")
    growth = peaks[1] / peaks[0] - 1
    verdict = "within" if abs(growth) <= 0.10 else "NOT within"
    print(f"\npeak RSS 300 s vs 30 s: {100 * growth:+.1f}% ({verdict} 10%)")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="3 repeats of ~0.2 s, learners 1, 256, 4096")
    p.add_argument("--threads", type=int, default=1, help="torch intra-op threads (default 1)")
    p.add_argument("--critic", default=None, help="critic model (default: the default config's)")
    p.add_argument("--actor", default=None, help="action model (default: the default config's)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--learners", type=int, nargs="+", default=None, help="default 1 256 4096 65536")
    p.add_argument("--impl", default="abcde", help="which to run: a-d, and e for (d) unrolled")
    p.add_argument("--repeats", type=int, default=None, help="timed repeats (default 5, quick 3)")
    p.add_argument("--seconds", type=float, default=None, help="target seconds per repeat")
    p.add_argument("--unroll", type=int, default=2, help="steps per compiled call of the unrolled (d)")
    p.add_argument("--plain-learners", type=int, default=64, help="(a) is measured on at most this many")
    p.add_argument("--memory", action="store_true", help="peak RSS for 30 s and 300 s of learning")
    p.add_argument("--learners-memory", type=int, default=4096)
    p.add_argument(
        "--warm-cache", action="store_true", help="reuse inductor's cache (compile times then lie)"
    )
    p.add_argument("--memory-child", type=float, default=None, dest="child_seconds", help=argparse.SUPPRESS)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    IMPLEMENTATIONS["e"] = f"(d) fused compiled, {args.unroll} steps/call"
    if args.child_seconds is not None:
        return memory_child(args)
    if args.memory:
        return memory(args)
    sizes = args.learners or ([1, 256, 4096] if args.quick else [1, 256, 4096, 65536])
    args.repeats = args.repeats or (3 if args.quick else 5)
    args.seconds = args.seconds or (0.2 if args.quick else 0.5)
    cfg = config(args, 1)
    print(
        f"# bench_learn: critic={cfg.critic.name} actor={cfg.actor.name} dtype={cfg.dtype} "
        f"device={args.device} threads={args.threads} torch={torch.__version__} "
        f"unrolled (d): {args.unroll} steps/call"
    )
    print(
        f"# load average at start: {' '.join(f'{v:.2f}' for v in os.getloadavg())} on {os.cpu_count()} CPUs\n"
    )
    results = {}
    for n in sizes:
        for impl in args.impl:
            results[(impl, n)] = r = measure(impl, args, n)
            extra = f", compile {r['compile_s']:.1f} s" if r["compile_s"] is not None else ""
            print(
                f"  {IMPLEMENTATIONS[impl]:32s} N={n:6d}: {fmt_rate(r['rate'])} learner-steps/s{extra}",
                file=sys.stderr,
            )
    print("## Learner steps per second (wall clock, median; ratio to (a))\n")
    print("\n".join(table(results, sizes, "rate")))
    print("\n## The same from process CPU time (less sensitive to other jobs on the machine)\n")
    print("\n".join(table(results, sizes, "cpu_rate")))
    if 1 in sizes:
        print("\n## ms per step at learners=1 (wall, median)\n")
        for impl, label in IMPLEMENTATIONS.items():
            if (impl, 1) in results:
                print(f"- {label}: {results[(impl, 1)]['ms_per_step']:.4f} ms")
    for impl in "de":
        compiled = [(n, r["compile_s"]) for (i, n), r in results.items() if i == impl]
        if compiled:
            print(f"\n## Compile time of {IMPLEMENTATIONS[impl]} (first call, per number of learners)\n")
            print(", ".join(f"N={n}: {s:.1f} s" for n, s in compiled))
    print(f"\n# load average at end: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
