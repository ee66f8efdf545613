"""scripts/robustness.py: model error three ways, on true plants whose parameters differ from nominal."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from slvsc_torch.plants import CartPole

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import robustness  # noqa: E402
from robustness import physical_parameters  # noqa: E402

TINY = [
    "compile=never",  # the script compiles by default; a cold compile here would cost a minute
    "plant=pendulum",
    "learners=16",
    "learn_s=1.0",
    "eval.episodes=2",
    "eval.episode_s=4.0",
    "eval.settle_s=2.0",
]


def test_the_changed_parameters_are_the_plants_masses_lengths_and_friction():
    params = physical_parameters({"_target_": "slvsc_torch.plants.CartPole", "m_c": 2.0})
    assert params == {"m_c": 2.0, "m": 0.1, "l": 0.5, "mu_c": 0.0005, "mu_p": 0.000002}
    assert CartPole().g == 9.8  # gravity and tau are not model error: left out above


def test_each_way_meets_the_true_plant(tmp_path):
    out = tmp_path / "rows.jsonl"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "robustness.py"), *TINY, "--params", "l", "--changes", "3.0",
         "--out", str(out)], capture_output=True, text=True, cwd=ROOT, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    nominal, longer = (json.loads(line) for line in out.read_text().splitlines())
    assert longer["values"] == {"l": 4.0} and longer["label"] == "l +300%"
    # a rod four times as long needs 20 N m to hold at the horizontal: the 2 N m controllers designed
    # or learned for the nominal rod lose it from some starts, which the nominal rod never does
    assert nominal["frozen"]["success_rate"] == 1.0 and nominal["lqr"]["success_rate"] == 1.0
    assert longer["frozen"]["final_abs_theta_max"] != nominal["frozen"]["final_abs_theta_max"]
    assert "| l +300% |" in proc.stdout


@pytest.mark.parametrize(
    "args, message",
    [(["--params", "g"], "--params ['g'] is not allowed"),
     (["--ways", "fly"], "--ways ['fly'] is not allowed"),
     (["--changes", "-1.0"], "each must be > -1")],
)  # fmt: skip
def test_bad_arguments_are_one_line(args, message, capsys):
    with pytest.raises(SystemExit) as exit_:
        robustness.main([*TINY, *args])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and message in err and err.count("\n") == 1
