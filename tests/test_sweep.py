"""Optuna searches through Hydra's sweeper plugin: train.py returns the success rate it maximizes."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytest.importorskip("hydra_plugins.hydra_optuna_sweeper")

ROOT = Path(__file__).resolve().parents[1]
TINY = [
    "learners=4",
    "learn_s=0.4",
    "eval.episodes=2",
    "eval.episode_s=1.0",
    "eval.settle_s=0.5",
    "log.tensorboard=false",
    "log.progress=false",
]


def test_two_optuna_trials_maximize_the_returned_success_rate(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "train.py"),
            "-m",
            "hydra/sweeper=optuna_gamma",
            "hydra.sweeper.n_trials=2",
            *TINY,
            f"hydra.sweep.dir={tmp_path}",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=240,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    rates = []
    for trial in ("0", "1"):
        config = yaml.safe_load((tmp_path / trial / ".hydra" / "config.yaml").read_text())
        assert 0.9 <= config["gamma"] <= 0.98  # drawn from the example's search space
        rates.append(json.loads((tmp_path / trial / "metrics.json").read_text())["success_rate"])
    assert not (tmp_path / "2").exists()
    results = yaml.safe_load((tmp_path / "optimization_results.yaml").read_text())
    assert isinstance(results["best_value"], float) and results["best_value"] == max(rates)
    assert 0.9 <= results["best_params"]["gamma"] <= 0.98
    assert sum(line.startswith("success ") for line in proc.stderr.splitlines()) == 2
