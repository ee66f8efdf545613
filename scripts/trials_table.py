"""Si and Wang's table on their own protocol: success and mean trials to balance, beside the papers'.

    python scripts/trials_table.py                               # default, 7 conditions, 1000 learners
    python scripts/trials_table.py --methods default nonlinear --starts he --learners 1000
    python scripts/trials_table.py --methods grhdp --conditions 0 1 5
    python scripts/trials_table.py --methods si_wang --learners 20 --conditions 0
    python scripts/trials_table.py --plant triple_link_cartpole --learners 100   # their Table 5's columns

Each row runs ``python scripts/train.py protocol=trials <method> <condition> <starts>`` (printed in
the table) in this process: every learner learns online, restarting after each failure, until one
trial lasts ``protocol.balance_steps`` (6000 steps, 120 s) or ``protocol.max_trials`` (1000) trials
have failed. The anchors' columns are Si and Wang (2001) and He, Ni and Fu (2012), as
``../shared/ANCHORS.md`` gathers them: success %, mean trials. Extra ``key=value`` arguments are
passed to every run (e.g. ``protocol.balance_steps=600000``). A markdown table is printed and written
with the per-run metrics to ``--out`` (default ``outputs/trials_table``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import torch

from slvsc_torch.build import compose
from slvsc_torch.config import ConfigError
from slvsc_torch.runner import train

# condition, overrides, (Si and Wang: success %, mean trials), (He, Ni and Fu: success %, mean trials)
CONDITIONS = [
    ("noise free", [], (100, 6), (100, 13.7)),
    ("actuator uniform 5%", ["noise.actuator_uniform=0.05"], (100, 8), (100, 16.1)),
    ("actuator uniform 10%", ["noise.actuator_uniform=0.1"], (100, 14), (100, 20.6)),
    ("sensors uniform 5%", ["noise.sensor_uniform=0.05"], (100, 32), (100, 12.6)),
    ("sensors uniform 10%", ["noise.sensor_uniform=0.1"], (100, 54), (100, 14.4)),
    ("sensors Gaussian var 0.1", ["noise.sensor_gaussian_var=0.1"], (100, 164), (100, 15.0)),
    ("sensors Gaussian var 0.2", ["noise.sensor_gaussian_var=0.2"], (100, 193), (100, 21.3)),
]
# the triple link's columns (He, Ni and Fu, Table 5; Si and Wang's figures as they quote them), in the
# order of CONDITIONS
TRIPLE_LINK_ANCHORS = [
    ((97, 1194), (99, 571.4)),
    ((92, 1239), (99, 596.9)),
    ((84, 1852), (99, 673.1)),
    ((89, 1317), (99, 620.1)),
    ((80, 1712), (99, 657.9)),
    ((85, 1508), (80, 1170.4)),
    ((76, 1993), (50, 1372.2)),
]
# each plant the table runs on, and its papers' columns per condition
ANCHORS = {
    "cartpole": [(si, he) for _, _, si, he in CONDITIONS],
    "triple_link_cartpole": TRIPLE_LINK_ANCHORS,
}
METHODS = {
    "default": [],
    "nonlinear": ["critic=mlp", "actor=mlp"],
    "grhdp": ["rule=grhdp"],
    "si_wang": ["rule=si_wang"],
}
# starts (and restarts) for the cart-pole's state (theta, y, theta', y'): the plant's (theta within
# 0.1 rad, the rest 0); He, Ni and Fu's (theta within 0.1 deg, theta' within about 0.5 deg/s, the cart
# at rest: conf/published/grhdp_cartpole.yaml's); Si and Wang's code (the zero state)
STARTS = {
    "plant": [],
    "he": ["++plant.init_half_width=[0.0017453292519943296,0.0,0.008726646259971648,0.0]"],
    "zero": ["++plant.init_half_width=[0.0,0.0,0.0,0.0]"],
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--methods", nargs="+", default=["default"], choices=list(METHODS))
    ap.add_argument("--conditions", nargs="+", type=int, default=list(range(len(CONDITIONS))),
                    help="indices into the seven conditions (0: noise free)")  # fmt: skip
    ap.add_argument("--plant", default="cartpole", choices=list(ANCHORS),
                    help="the plant, and the papers' columns for it")  # fmt: skip
    ap.add_argument("--starts", default="plant", choices=list(STARTS))
    ap.add_argument("--learners", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--compile", default="always", choices=["auto", "always", "never"])
    ap.add_argument("--out", default="outputs/trials_table")
    ap.add_argument("overrides", nargs="*", help="key=value passed to every run")
    args = ap.parse_args(argv)
    bad = [i for i in args.conditions if not 0 <= i < len(CONDITIONS)]
    if bad:
        print(f"error: --conditions {bad} is not allowed; allowed: 0..{len(CONDITIONS) - 1}", file=sys.stderr)
        return 2
    if args.plant != "cartpole" and args.starts != "plant":
        print(f"error: --starts {args.starts} is not allowed with --plant {args.plant}; allowed: plant "
              "(he and zero are the cart-pole's states)", file=sys.stderr)  # fmt: skip
        return 2
    plant = [] if args.plant == "cartpole" else [f"plant={args.plant}"]
    prefix = "" if args.plant == "cartpole" else f"{args.plant}-"  # the cart-pole's file names as before
    torch.set_num_threads(1)
    out = Path(args.out)
    rows = []
    for method in args.methods:
        for i in args.conditions:
            name, noise, _, _ = CONDITIONS[i]
            si, he = ANCHORS[args.plant][i]
            extra = [f"learners={args.learners}", f"seed={args.seed}", f"compile={args.compile}",
                     "log.tensorboard=false", "log.progress=false"]  # fmt: skip
            given = ["protocol=trials", *plant, *METHODS[method], *noise, *STARTS[args.starts]]
            given += args.overrides
            try:
                cfg = compose([*given, *extra])
            except ConfigError as exc:
                print(f"error: {exc}", file=sys.stderr)
                return 2
            run_dir = out / f"{prefix}{method}-{i}-{args.starts}"
            t0 = time.perf_counter()
            m = train(cfg, run_dir)
            row = {"method": method, "condition": name, "si_wang": si, "he_ni_fu": he, "metrics": m,
                   "command": "python scripts/train.py " + " ".join(given + extra[:2]),
                   "wall_s": time.perf_counter() - t0}  # fmt: skip
            rows.append(row)
            print(_line(row), flush=True)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{prefix}table-{args.starts}.json").write_text(json.dumps(rows, indent=2) + "\n")
    table = _table(rows, args)
    (out / f"{prefix}table-{args.starts}.md").write_text(table)
    print(table)
    return 0


def _cell(m: dict) -> str:
    lo, hi = m["success_ci95"]
    mean = "-" if math.isnan(m["trials_mean"]) else f"{m['trials_mean']:.1f}"
    return f"{m['success_rate']:.3f} [{lo:.3f}, {hi:.3f}] | {mean}"


def _line(row: dict) -> str:
    m = row["metrics"]
    tail = f"max {m['trials_max']} | plant {m['plant_s_mean']:.0f} s | {row['wall_s']:.0f} s wall"
    return f"{row['method']:>9} | {row['condition']:<25} | {_cell(m)} | median {m['trials_median']} | {tail}"


def _table(rows: list[dict], args) -> str:
    methods = list(dict.fromkeys(r["method"] for r in rows))
    head = "| condition | " + " | ".join(f"{m}: success [95% CI] | {m}: mean trials" for m in methods)
    head += " | Si and Wang: % / trials | He, Ni and Fu: % / trials |\n"
    head += "|---" * (1 + 2 * len(methods) + 2) + "|\n"
    body = ""
    for name, *_ in CONDITIONS:
        mine = [r for r in rows if r["condition"] == name]
        if not mine:
            continue
        cells = {r["method"]: _cell(r["metrics"]) for r in mine}
        si, he = mine[0]["si_wang"], mine[0]["he_ni_fu"]
        body += f"| {name} | " + " | ".join(cells.get(m, "- | -") for m in methods)
        body += f" | {si[0]} / {si[1]} | {he[0]} / {he[1]} |\n"
    note = (f"\n{args.learners} learners, seed {args.seed}, starts `{args.starts}`; "
            f"extra overrides: {args.overrides or 'none'}.\n")  # fmt: skip
    return head + body + note


if __name__ == "__main__":
    sys.exit(main())
