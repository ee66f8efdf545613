"""The plant suite's one command (``scripts/suite/run.py``): one table, a summary line over the held
plants, a user's plant through ``--config-dir``, and a plant that fails to run reported on its own
line while the others run on."""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pytest

from scripts.suite import run

FAST = ["--seeds", "3", "--learners", "4", "--times", "0.2,0.4", "--no-baselines"]
SHORT_EVAL = ["eval.episodes=1", "eval.episode_s=1.0", "eval.settle_s=0.5"]


@pytest.mark.slow
def test_the_suite_prints_one_row_per_plant_and_a_summary_per_learning_time(capsys):
    assert run.main(["--plants", "pendulum", *FAST, *SHORT_EVAL]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[1].startswith("| plant | held |") and out[1].endswith("| learned 0.2 s | learned 0.4 s |")
    row = next(line for line in out if line.startswith("| pendulum |"))
    assert row.count("[") == 2  # the two learning times' intervals, the baselines skipped
    assert [line.split(" over ")[0] for line in out if line.startswith("summary")] == [
        "summary at 0.2 s",
        "summary at 0.4 s",
    ]


def test_a_users_plant_joins_through_config_dir_and_a_broken_one_fails_alone(tmp_path, monkeypatch, capsys):
    (tmp_path / "plant").mkdir()
    shutil.copy("tests/two_masses.py", tmp_path / "my_plants.py")
    (tmp_path / "plant" / "two_masses.yaml").write_text("_target_: my_plants.TwoMasses\n")
    (tmp_path / "plant" / "broken.yaml").write_text("_target_: my_plants.NoSuchPlant\n")
    monkeypatch.setenv("PYTHONPATH", str(tmp_path))
    out = tmp_path / "suite.json"
    argv = [
        "--config-dir",
        str(tmp_path),
        "--plants",
        "broken,two_masses",
        "--out",
        str(out),
        *FAST,
        *SHORT_EVAL,
    ]
    assert run.main(argv) == 1
    captured = capsys.readouterr()
    assert "| broken | error |" in captured.out and "| two_masses | yes |" in captured.out
    assert "summary at 0.4 s over 1 held plants" in captured.out
    assert "error: broken: train.py" in captured.err and "cannot be imported" in captured.err
    # each learning run's folder is kept beside --out (the broken plant's too), the 0.4-s run resumed
    # from the 0.2-s one
    assert [p.name for p in sorted((tmp_path / "suite_runs").iterdir())] == [
        "broken_3_0.2",
        "two_masses_3_0.2",
        "two_masses_3_0.4",
    ]
    assert (tmp_path / "suite_runs" / "two_masses_3_0.4" / "metrics.json").is_file()


def test_a_plant_outside_the_suite_is_refused_with_the_allowed_names(capsys):
    with pytest.raises(SystemExit):
        run.main(["--plants", "nope"])
    assert "'nope' is not a suite plant; allowed: cartpole" in capsys.readouterr().err


def test_a_bad_override_is_refused_before_any_run(capsys):
    with pytest.raises(SystemExit):
        run.main(["--plants", "pendulum", "gamma=2"])
    assert "override: gamma=2" in capsys.readouterr().err


def test_an_override_is_checked_against_the_plants_asked_for():
    run.parse(["--plants", "spring_chain", "surface.delta=[0.3,0.3,0.3]"])  # three coordinates
    with pytest.raises(SystemExit):
        run.parse(["--plants", "cartpole", "surface.delta=[0.3,0.3,0.3]"])


def test_every_suite_command_the_docs_print_parses():
    root = Path(__file__).resolve().parents[1]
    found = []
    for doc in ("README.md", "docs/suite.md"):
        text = (root / doc).read_text()
        found += re.findall(r"python scripts/suite/run\.py([^`#\n]*)", text)
    assert len(found) >= 3
    for command in found:
        argv = [a for a in shlex.split(command) if a != "OVERRIDE"]
        if "--config-dir" in argv:  # a folder of the user's
            continue
        run.parse(argv)
