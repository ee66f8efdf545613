"""A frozen controller exports to one file that runs where slvsc_torch is not installed."""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from slvsc_torch import load_controller
from slvsc_torch.io.export import ExportError, export_controller, load_exported
from slvsc_torch.runner import train
from tests.conftest import small_config

ROOT = Path(__file__).resolve().parents[1]
TORCH_SITE = str(Path(torch.__file__).resolve().parents[1])  # the site-packages folder that holds torch

# Runs with -I (no environment variables, no user site, no script folder or cwd on sys.path) and -S (no
# site: the .pth files, among them the editable install's finder of slvsc_torch, are not processed); only
# the folder that holds torch (and numpy, sympy...) is put on sys.path.
STANDALONE = """
import sys
sys.path.append(sys.argv[1])
try:
    import slvsc_torch
except ImportError:
    pass
else:
    raise SystemExit(f"slvsc_torch is importable from {slvsc_torch.__file__}")
import torch
states = torch.load(sys.argv[2])
policy = torch.export.load(sys.argv[3]).module()
scripted = torch.jit.load(sys.argv[4])
torch.save({"exported": policy(states), "scripted": scripted(states), "one": policy(states[:1])}, sys.argv[5])
"""


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    torch.set_num_threads(1)
    train(small_config(**{"log.tensorboard": False}), out)
    return out / "checkpoints" / "last.pt"


def random_states(n: int, dtype=torch.float32) -> torch.Tensor:
    g = torch.Generator().manual_seed(0)
    scale = torch.tensor([0.25, 2.5, 2.0, 3.0], dtype=torch.float64)  # around the failure limits
    return ((2 * torch.rand(n, 4, generator=g, dtype=torch.float64) - 1) * scale).to(dtype)


def test_exported_controller_runs_without_the_package_and_gives_the_same_forces(checkpoint, tmp_path):
    frozen = load_controller(checkpoint, learner=1)
    assert export_controller(frozen, tmp_path / "ctrl.pt2") == "torch.export"
    assert export_controller(frozen, tmp_path / "ctrl_ts.pt", method="torchscript") == "torchscript"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ctrl.pt2", "ctrl_ts.pt"]  # no temporary left
    states = random_states(10_000)
    torch.save(states, tmp_path / "states.pt")
    elsewhere = tmp_path / "cwd"
    elsewhere.mkdir()
    args = [TORCH_SITE, *(str(tmp_path / f) for f in ("states.pt", "ctrl.pt2", "ctrl_ts.pt", "forces.pt"))]
    proc = subprocess.run(
        [sys.executable, "-I", "-S", "-c", STANDALONE, *args],
        cwd=elsewhere,
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    forces = torch.load(tmp_path / "forces.pt")
    expected = frozen(states)
    assert expected.shape == (10_000, 1) and set(expected.unique().tolist()) == {-10.0, 10.0}
    assert torch.equal(forces["exported"], expected)
    assert torch.equal(forces["scripted"], expected)
    assert torch.equal(forces["one"], expected[:1])  # the batch dimension is dynamic, down to 1
    other = load_controller(checkpoint, learner=2)(states)
    assert not torch.equal(other, expected)  # a test that can fail: learners differ on these states


def test_load_exported_reads_either_format_with_its_description(checkpoint, tmp_path):
    frozen = load_controller(checkpoint, learner=0)
    states = random_states(100)
    for name, method in (("a.pt2", "torch.export"), ("b.pt", "torchscript")):
        export_controller(frozen, tmp_path / name, method=method, metadata={"learner": 0})
        module, meta = load_exported(tmp_path / name)
        assert torch.equal(module(states), frozen(states))
        assert meta["learner"] == 0 and meta["input_limits"] == [10.0] and meta["dtype"] == "float32"
        assert meta["load"].startswith("torch.export.load" if method == "torch.export" else "torch.jit.load")


def test_export_refuses_a_directory_or_an_unwritable_path_in_one_line(checkpoint, tmp_path):
    frozen = load_controller(checkpoint, learner=0)
    with pytest.raises(ExportError, match="is a directory"):
        export_controller(frozen, tmp_path)
    (tmp_path / "file").write_text("")
    with pytest.raises(ExportError, match="cannot be written"):
        export_controller(frozen, tmp_path / "file" / "ctrl.pt2")
    with pytest.raises(ExportError, match="method='onnx' is not known"):
        export_controller(frozen, tmp_path / "ctrl.pt2", method="onnx")


def run_export(*args, cwd=ROOT):
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "export.py"), *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=240,
    )


def test_the_script_writes_the_file_and_says_how_to_load_it(checkpoint, tmp_path):
    out = tmp_path / "sub" / "ctrl.pt2"
    proc = run_export(f"checkpoint={checkpoint}", "learner=3", f"out={out}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    printed = json.loads(proc.stdout)
    assert printed["format"] == "torch.export" and printed["learner"] == 3 and out.is_file()
    assert "torch.export.load" in proc.stderr
    module, meta = load_exported(out)
    states = random_states(1000)
    assert torch.equal(module(states), load_controller(checkpoint, learner=3)(states))
    assert meta["checkpoint"] == str(checkpoint) and meta["learner"] == 3


@pytest.mark.parametrize(
    ("args", "phrase"),
    [
        (["checkpoint={tmp}/none.pt"], "does not exist"),
        (["checkpoint={ckpt}", "learner=4"], "learner=4 is not allowed; this checkpoint has learners 0..3"),
        (["checkpoint={ckpt}", "out={tmp}/file/ctrl.pt2"], "cannot be written"),
    ],
)
def test_the_script_refuses_bad_input_in_one_line(checkpoint, tmp_path, args, phrase):
    (tmp_path / "file").write_text("")
    proc = run_export(*(a.format(tmp=tmp_path, ckpt=checkpoint) for a in args))
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and phrase in lines[0], proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]  # nothing written


@pytest.mark.parametrize(
    ("args", "phrase"),
    [
        (["checkpoint={ckpt}", "learner=-1"], "learner=-1 is not allowed"),
        (["checkpoint={ckpt}", "learner=one"], "learner='one' is not allowed"),
        (["checkpoint={ckpt}", "out={tmp}"], "is a directory"),
        (["learner=1"], "checkpoint=PATH is required"),
        (["checkpoint={ckpt}", "lerner=1"], "argument 'lerner=1' is not known"),
    ],
)
def test_the_scripts_other_refusals_in_process(checkpoint, tmp_path, capsys, args, phrase):
    spec = importlib.util.spec_from_file_location("export_script", ROOT / "scripts" / "export.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    with pytest.raises(SystemExit) as stop:
        script.main([a.format(tmp=tmp_path, ckpt=checkpoint) for a in args])
    assert stop.value.code == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.startswith("error: ") and phrase in captured.err
    assert len(captured.err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []
