"""The plant suite: one configuration of the learner on every plant, in one table.

    python scripts/suite/run.py [--plants a,b] [--seeds 100,101,102] [--jobs 2] [OVERRIDE ...]
    PYTHONPATH=. python scripts/suite/run.py --config-dir my_conf --plants my_arm,cartpole   # your own

Each plant is run as a user runs a plant: ``scripts/train.py`` and ``scripts/evaluate.py`` in their own
processes, the suite's own plants (``scripts/suite/suite_plants.py``) selected through the config search
path (``scripts/suite/conf``, and ``--config-dir``'s folder for a user's plants) and ``_target_``, the
shipped ones by name. Per plant and seed: the saturated and
the bang-bang LQR (``controller=lqr``, model-based: they see the plant), the learner with learning off,
and the learner's success after ``--times`` seconds of learning (one run, resumed from its checkpoint
at each later time, so the 120-s figure is the 30-s run carried on). A plant that the bang-bang LQR
does not hold from every start is marked ``no`` and, unless ``--all``, not learned on nor counted in
the summary line (the worst plant and the mean over the counted ones). ``OVERRIDE``s (Hydra's
``key=value``) go to every learning run: the configuration under test. With ``--out suite.json`` the
rows are written there as they end and each learning run's folder (its ``metrics.json`` and
checkpoint) is kept in ``suite_runs/PLANT_SEED_TIME/``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SUITE_DIR = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(SUITE_DIR))  # suite_plants, for the overrides' check in parse()
from slvsc_torch.build import compose  # noqa: E402
from slvsc_torch.errors import ConfigError  # noqa: E402
from slvsc_torch.evaluation.metrics import wilson_interval  # noqa: E402

SHIPPED = ("cartpole", "pendulum", "two_link_arm", "acrobot", "triple_link_cartpole")
OWN = (
    "servo",
    "horizontal_arm",
    "spring_chain",
    "ball_beam",
    "reaction_wheel_pendulum",
    "double_pendulum_cart",
    "furuta_pendulum",
    "pendubot",
)
PLANTS = SHIPPED + OWN
# the model-based laws (they see D, C and phi): the LQR saturated and bang-bang, and the sliding-mode law
BASELINES = {
    "lqr_saturate": ("controller=lqr", "controller.output=saturate"),
    "lqr_bang_bang": ("controller=lqr", "controller.output=bang_bang"),
    "smc": ("controller=smc",),
}
# a plant is counted where one of these holds every start: the bang-bang LQR (a law in Omega), or the
# sliding-mode law, whose bang-bang part holds the fully actuated plants where the identity-weighted
# bang-bang LQR chatters outside their target bands
HOLDERS = ("lqr_bang_bang", "smc")
LOGS = ("log.tensorboard=false", "log.figure=false", "log.progress=false")
QUIET = (*LOGS, "checkpoint.every_s=1000")  # train.py's: one checkpoint, at the end


def search_path(config_dirs: list[Path]) -> str:
    """The Hydra override that searches ``config_dirs`` after conf/ (``plant=NAME`` finds them)."""
    return "hydra.searchpath=[" + ",".join(f"file://{d}" for d in config_dirs) + "]"


def run_json(script: str, args: list[str], config_dirs: list[Path]) -> dict:
    """``python scripts/SCRIPT args``'s metrics (the JSON line on stdout), with ``config_dirs``
    searched after conf/ for ``plant=NAME``; raises with its stderr's last line."""
    # the caller's PYTHONPATH, made absolute: the scripts run from the checkout's root
    given = [os.path.abspath(p) for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SUITE_DIR), *given])}
    cmd = [sys.executable, str(ROOT / "scripts" / script), search_path(config_dirs), *args]
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    if out.returncode != 0:
        lines = [ln for ln in out.stderr.strip().splitlines() if "HYDRA_FULL_ERROR" not in ln]
        tail = lines[-1:] or ["(no stderr)"]
        raise RuntimeError(f"{script} {' '.join(args)} failed: {tail[0]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def count(metrics: dict) -> tuple[int, int]:
    """(learners that succeeded, learners)."""
    n = int(metrics["n_learners"])
    return round(metrics["success_rate"] * n), n


def plant_seed(plant: str, seed: int, args, overrides: list[str], work: Path) -> dict:
    """Every column of one plant at one seed: {column: (successes, learners)}; a run that fails
    leaves ``{"error": its line}`` with the columns done before it, and the other plants run on."""
    row: dict = {"held": False}
    try:
        return columns_of(plant, seed, args, overrides, work, row)
    except RuntimeError as exc:
        return {**row, "error": str(exc)}


def columns_of(plant: str, seed: int, args, overrides: list[str], work: Path, row: dict) -> dict:
    common = [f"plant={plant}", f"seed={seed}", f"learners={args.learners}", "threads=1"]
    dirs = args.config_dirs
    # eager unless the configuration says otherwise: compile=auto would start a background compile
    # (slvsc_torch.warm) for each new graph beside the suite's own jobs
    if not any(o.startswith("compile=") for o in overrides):
        overrides = ["compile=never", *overrides]
    if not args.no_baselines:
        for name, law in BASELINES.items():
            row[name] = count(run_json("evaluate.py", [*common, *LOGS, *law, "compile=never"], dirs))
    row["held"] = any(row[name][0] == row[name][1] for name in HOLDERS if name in row) or args.no_baselines
    if not (row["held"] or args.all):
        return row
    if not args.no_baselines:
        off = [*common, *QUIET, "learning=false", *overrides]
        row["off"] = count(run_json("train.py", off, dirs))
    previous = None
    for t in args.times:
        run_dir = work / f"{plant}_{seed}_{t:g}"
        extra = [f"hydra.run.dir={run_dir}", f"learn_s={t}"]
        if previous is not None:
            extra.append(f"resume={previous / 'checkpoints' / 'last.pt'}")
            m = run_json("train.py", [*extra, *QUIET], dirs)
        else:
            m = run_json("train.py", [*common, *QUIET, *extra, *overrides], dirs)
        row[f"learn_{t:g}"] = count(m)
        previous = run_dir
    return row


@contextlib.contextmanager
def run_folder(out: Path | None) -> Iterator[Path]:
    """Where the learning runs go: ``OUT_runs/`` beside ``--out`` (kept), else a temporary folder."""
    if out is None:
        with tempfile.TemporaryDirectory(prefix="suite_") as tmp:
            yield Path(tmp)
    else:
        folder = out.with_name(f"{out.stem}_runs")
        folder.mkdir(parents=True, exist_ok=True)
        yield folder


def tuple_key(key: str) -> tuple[str, int]:
    plant, _, seed = key.rpartition("/")
    return plant, int(seed)


def cell(counts: list[tuple[int, int]] | None) -> str:
    if not counts:
        return "-"
    k, n = sum(c[0] for c in counts), sum(c[1] for c in counts)
    lo, hi = wilson_interval(k, n)
    return f"{k / n:.3f} [{lo:.3f}, {hi:.3f}]"


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line, checked before any work: ``args`` with ``plants``, ``seeds`` and ``times`` as
    lists; a bad flag or override exits with one line naming it (argparse's ``error``)."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--plants", default=",".join(PLANTS), help="comma-separated (default: the whole suite)")
    ap.add_argument("--seeds", default="100,101,102", help="comma-separated; pooled in the table")
    ap.add_argument("--learners", type=int, default=256)
    ap.add_argument("--times", default="30,120", help="seconds of learning, comma-separated, increasing")
    ap.add_argument("--jobs", type=int, default=1, help="processes at once (one torch thread each)")
    ap.add_argument("--all", action="store_true", help="also learn on plants no model-based law holds")
    ap.add_argument("--no-baselines", action="store_true", help="skip the LQR and learning-off columns")
    ap.add_argument(
        "--out",
        type=Path,
        default=None,
        help="write each row here as it ends (JSON), the runs' folders in OUT_runs/; a rerun keeps them",
    )
    ap.add_argument(
        "--config-dir",
        type=Path,
        default=None,
        help="your own conf/ folder: its plant/NAME.yaml join the suite",
    )
    ap.add_argument("overrides", nargs="*", help="Hydra overrides for every learning run")
    args = ap.parse_args(argv)
    args.plants = plants = [p for p in args.plants.split(",") if p]
    args.config_dirs, known = [SUITE_DIR / "conf"], PLANTS
    if args.config_dir is not None:
        if not (args.config_dir / "plant").is_dir():
            ap.error(f"--config-dir {args.config_dir}: it has no plant/ folder of plant yamls")
        args.config_dirs.append(args.config_dir.resolve())
        known += tuple(p.stem for p in (args.config_dir / "plant").glob("*.yaml"))
    unknown = [p for p in plants if p not in known]
    if unknown:
        ap.error(f"--plants: {unknown[0]!r} is not a suite plant; allowed: {', '.join(known)}")
    try:
        args.seeds = seeds = [int(s) for s in args.seeds.split(",") if s]
        args.times = [float(t) for t in args.times.split(",") if t]
    except ValueError:
        ap.error("--seeds and --times take comma-separated numbers, e.g. --seeds 100,101 --times 30,120")
    if not seeds or not args.times or sorted(args.times) != args.times or min(args.times) <= 0:
        ap.error("--seeds needs one seed at least and --times increasing positive seconds")
    if args.learners < 1 or args.jobs < 1:
        ap.error("--learners and --jobs must be at least 1")
    bad = [o for o in args.overrides if "=" not in o]
    if bad:
        ap.error(f"override {bad[0]!r} is not key=value")
    # the configuration under test, composed here rather than failing in every run: with the first
    # plant that takes the overrides (one with three coordinates takes a surface.delta of three values
    # that the others refuse; those rows then fail alone), else with the default plant (a user's plant
    # imports only in its runs, under their PYTHONPATH); refused if none does
    errors = []
    for plant in [*plants, None]:
        try:
            chosen = [] if plant is None else [search_path(args.config_dirs), f"plant={plant}"]
            compose([*chosen, *args.overrides])
            break
        except ConfigError as exc:
            errors.append(exc)
    else:
        ap.error(f"override: {errors[0]}")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    plants, seeds = args.plants, args.seeds
    # each (plant, seed) row is written to --out as it ends, and a rerun with the same --out and the
    # same configuration runs only the rows it lacks: a stopped suite loses no finished row
    setup = {"learners": args.learners, "times": args.times, "overrides": args.overrides}
    rows = {}
    if args.out is not None and args.out.is_file():
        saved = json.loads(args.out.read_text())
        if {k: saved.get(k) for k in setup} == setup:
            rows = {tuple_key(k): v for k, v in saved.get("rows", {}).items() if "error" not in v}
    todo = [(p, s) for p in plants for s in seeds if (p, s) not in rows]
    with run_folder(args.out) as work, ThreadPoolExecutor(args.jobs) as pool:
        jobs = {pool.submit(plant_seed, p, s, args, args.overrides, work): (p, s) for p, s in todo}
        for job in as_completed(jobs):
            rows[jobs[job]] = job.result()
            if args.out is not None:
                done = {f"{p}/{s}": r for (p, s), r in rows.items()}
                args.out.write_text(json.dumps({**setup, "rows": done}, indent=1))
    columns = [*BASELINES, "off", *(f"learn_{t:g}" for t in args.times)]
    heads = ["saturated LQR", "bang-bang LQR", "SMC", "learning off"]
    heads += [f"learned {t:g} s" for t in args.times]
    print(
        f"suite: {len(seeds)} seed(s) {seeds} x {args.learners} learners; "
        f"overrides: {' '.join(args.overrides) or '(none)'}"
    )
    print("| plant | held | " + " | ".join(heads) + " |")
    print("|---|---|" + "---|" * len(heads))
    table, failed = {}, False
    for p in plants:
        per_seed = [rows[(p, s)] for s in seeds]
        held = all(r["held"] for r in per_seed)
        errors = [r["error"] for r in per_seed if "error" in r]
        table[p] = {"held": held and not errors, **{c: [r[c] for r in per_seed if c in r] for c in columns}}
        cells = [cell(table[p][c]) for c in columns]
        mark = "error" if errors else "yes" if held else "no"
        print(f"| {p} | {mark} | " + " | ".join(cells) + " |")
        for e in errors[:1]:
            print(f"error: {p}: {e}", file=sys.stderr)
        failed = failed or bool(errors)
    for t in args.times:
        c = f"learn_{t:g}"
        rates = {
            p: sum(k for k, _ in v[c]) / sum(n for _, n in v[c])
            for p, v in table.items()
            if v["held"] and v[c]
        }
        if rates:
            worst = min(rates, key=lambda p: rates[p])
            mean = sum(rates.values()) / len(rates)
            print(
                f"summary at {t:g} s over {len(rates)} held plants: "
                f"worst {worst} {rates[worst]:.3f}, mean {mean:.3f}"
            )
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
