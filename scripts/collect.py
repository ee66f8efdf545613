"""Gather a sweep's metrics into one table: ``python scripts/collect.py SWEEP_DIR``.

Reads every ``SWEEP_DIR/*/metrics.json`` with the job's overrides (``.hydra/overrides.yaml``) and
writes ``SWEEP_DIR/summary.csv`` and ``SWEEP_DIR/summary.md``; the markdown table is also printed.
The per-coordinate columns (``final_abs_<name>_max``) are those of the plants in the sweep, named by
their spec (the cart-pole's ``theta``, the arm's ``theta1`` and ``theta2``, ...).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

COLUMNS = ("success_rate", "success_ci95", "no_failure_rate", "failures_mean")
TAIL = ("learner_steps_per_s", "wall_s", "diverged")


def read_overrides(job: Path) -> str:
    path = job / ".hydra" / "overrides.yaml"
    if not path.is_file():
        return ""
    items = [line[2:].strip() for line in path.read_text().splitlines() if line.startswith("- ")]
    return " ".join(items)


def collect(sweep: Path) -> list[dict]:
    files = sorted(sweep.glob("*/metrics.json"), key=lambda p: (len(p.parent.name), p.parent.name))
    runs = [(f.parent, json.loads(f.read_text())) for f in files]
    per_coordinate = []  # every plant's final_abs_<name>_max, in order of first appearance
    for _, metrics in runs:
        per_coordinate += [k for k in metrics if k.startswith("final_abs_") and k not in per_coordinate]
    rows = []
    for job, metrics in runs:
        row = {"job": job.name, "overrides": read_overrides(job)}
        row.update({k: metrics.get(k) for k in (*COLUMNS, *per_coordinate, *TAIL)})
        rows.append(row)
    return rows


def fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list):
        return "[" + ", ".join(fmt(v) for v in value) + "]"
    return "" if value is None else str(value)


def markdown(rows: list[dict]) -> str:
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(fmt(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep_dir", type=Path)
    args = parser.parse_args(argv)
    if not args.sweep_dir.is_dir():
        print(f"error: SWEEP_DIR={str(args.sweep_dir)!r} is not a directory", file=sys.stderr)
        return 2
    rows = collect(args.sweep_dir)
    if not rows:
        print(
            f"error: SWEEP_DIR={str(args.sweep_dir)!r} holds no */metrics.json (is it a sweep folder?)",
            file=sys.stderr,
        )
        return 2
    with open(args.sweep_dir / "summary.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows({k: fmt(v) if isinstance(v, list) else v for k, v in r.items()} for r in rows)
    table = markdown(rows)
    (args.sweep_dir / "summary.md").write_text(table)
    print(table, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
