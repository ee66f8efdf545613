"""What train.py prints: the metrics as JSON on stdout, one line for a person on stderr."""

import json
import re
import subprocess
import sys
from pathlib import Path

from slvsc_torch.cli import run_summary, shown_path

ROOT = Path(__file__).resolve().parents[1]
TINY = ["learners=4", "learn_s=0.4", "eval.episodes=2", "eval.episode_s=1.0", "eval.settle_s=0.5"]
SUMMARY = re.compile(
    r"success (\d\.\d{3}) \[(\d\.\d{3}), (\d\.\d{3})\] of (\d+) learners, (\d+\.\d) s, (\S+)"
)


def test_stdout_is_the_metrics_json_and_stderr_ends_with_the_summary_line(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "train.py"), *TINY, f"hydra.run.dir={out}"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=240,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = json.loads(proc.stdout)  # stdout holds the JSON and nothing else
    assert metrics == json.loads((out / "metrics.json").read_text())
    match = SUMMARY.fullmatch(proc.stderr.rstrip("\n").splitlines()[-1])
    assert match, proc.stderr[-500:]
    rate, lo, hi, learners, wall, folder = match.groups()
    assert float(rate) == round(metrics["success_rate"], 3)
    assert [float(lo), float(hi)] == [round(v, 3) for v in metrics["success_ci95"]]
    assert int(learners) == metrics["n_learners"] == 4
    assert float(wall) == round(metrics["wall_s"], 1)
    assert Path(folder) == out  # outside the working directory: the whole path


def test_the_summary_shows_a_run_folder_below_the_working_directory_relative_to_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    metrics = {"success_rate": 0.9724, "success_ci95": [0.9613, 0.98], "n_learners": 1000, "wall_s": 10.34}
    line = run_summary(metrics, tmp_path / "outputs" / "2026-12-16" / "02-30-00")
    assert line == "success 0.972 [0.961, 0.980] of 1000 learners, 10.3 s, outputs/2026-12-16/02-30-00"
    assert shown_path(tmp_path.parent / "elsewhere") == str(tmp_path.parent / "elsewhere")
