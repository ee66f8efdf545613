"""Plot success rate (with Wilson 95% intervals) against one swept config key, one line per sweep.

    python scripts/plot_sweep.py --key learn_s --out docs/learning_time.png \
        default=multirun/A paper=multirun/B
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def points(sweep: Path, key: str) -> list[tuple[float, float, float, float]]:
    rows = []
    for metrics_file in sweep.glob("*/metrics.json"):
        overrides = (metrics_file.parent / ".hydra" / "overrides.yaml").read_text().splitlines()
        values = [line[2:].split("=", 1)[1] for line in overrides if line[2:].split("=", 1)[0] == key]
        if not values:
            continue
        m = json.loads(metrics_file.read_text())
        rows.append((float(values[0]), m["success_rate"], *m["success_ci95"]))
    return sorted(rows)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--key", required=True, help="the swept override, e.g. learn_s")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("sweeps", nargs="+", help="LABEL=SWEEP_DIR")
    args = parser.parse_args(argv)
    fig, ax = plt.subplots(figsize=(6, 4))
    for item in args.sweeps:
        label, _, path = item.partition("=")
        rows = points(Path(path), args.key)
        if not rows:
            print(f"error: {path!r} has no job with the override {args.key}=...", file=sys.stderr)
            return 2
        x, y, lo, hi = zip(*rows, strict=True)
        ax.errorbar(
            x,
            y,
            yerr=[[a - b for a, b in zip(y, lo, strict=True)], [b - a for a, b in zip(y, hi, strict=True)]],
            marker="o",
            capsize=3,
            label=label,
        )
    ax.set_xlabel(args.key)
    ax.set_ylabel("success rate (Wilson 95%)")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
