"""Checkpoints: atomic writes, clear errors, and identical controllers and metrics after reload."""

import json

import pytest
import torch

import slvsc_torch
from slvsc_torch.build import build_controller, build_plant, limits_of, run_evaluation
from slvsc_torch.config import validate
from slvsc_torch.io import checkpoint as ckpt
from slvsc_torch.io.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from slvsc_torch.plants.base import out_of_bounds
from slvsc_torch.rng import STREAM_EVAL, random_states
from slvsc_torch.runner import evaluate_checkpoint, train
from tests.conftest import small_config


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    cfg = small_config()
    metrics = train(cfg, out)
    return cfg, out, metrics


def test_a_checkpoint_loads_with_weights_only(trained):
    _, out, _ = trained
    data = torch.load(out / "checkpoints" / "last.pt", weights_only=True)
    assert data["format"] == ckpt.FORMAT and data["step"] == 20
    assert set(data) >= {"config", "trainer", "trajectory", "torch_rng"}
    validate(data["config"])  # the resolved config as plain data


def test_reloaded_controller_gives_identical_actions(trained):
    cfg, out, _ = trained
    data = load_checkpoint(out / "checkpoints" / "last.pt")
    ctrl = build_controller(cfg, init=False)
    ctrl.load_state_dict(data["controller"])
    x = 0.2 * torch.randn(4, 50, 4)
    for i in range(cfg.learners):
        frozen = slvsc_torch.load_controller(out / "checkpoints" / "last.pt", learner=i)
        assert torch.equal(frozen(x[i]), ctrl.act(x)[i])
        assert frozen(x[i]).shape == (50, 1) and not frozen(x[i]).requires_grad


def test_reloaded_checkpoint_gives_identical_metrics(trained):
    cfg, out, metrics = trained
    again = evaluate_checkpoint(cfg, str(out / "checkpoints" / "last.pt"))
    for key in ("success_rate", "success_ci95", "final_abs_theta_max", "n_learners"):
        assert again[key] == metrics[key]
    assert json.loads((out / "metrics.json").read_text())["success_rate"] == metrics["success_rate"]


def test_frozen_controller_matches_the_protocol_run_on_the_batched_models(trained):
    # the protocol runs all learners' batched models at once; here each learner's FrozenController
    # from load_controller drives its own plant, one state at a time, from the same episode starts
    cfg, out, _ = trained
    ctrl = build_controller(cfg, init=False)
    ctrl.load_state_dict(load_checkpoint(out / "checkpoints" / "last.pt")["controller"])
    protocol = run_evaluation(cfg, build_plant(cfg), ctrl, record=True)
    plant, e = build_plant(cfg), cfg.eval
    limits = torch.tensor(limits_of(cfg))
    steps, settle = round(e.episode_s / cfg.plant.tau), round(e.settle_s / cfg.plant.tau)
    for i in range(cfg.learners):
        frozen = slvsc_torch.load_controller(out / "checkpoints" / "last.pt", learner=i)
        max_theta = 0.0  # largest |theta| for k >= settle over the learner's episodes
        for j in range(e.episodes):
            x = random_states(
                cfg.seed, torch.tensor(i), torch.tensor(j), cfg.init.half_width, STREAM_EVAL, torch.float32
            )
            trajectory, failed = [x], False
            for k in range(1, steps + 1):
                if not failed:  # a failed episode stops where it failed
                    x = plant.step(x, frozen(x))
                    failed = bool(out_of_bounds(x, limits))
                if k >= settle:
                    max_theta = max(max_theta, abs(float(x[0])))
                trajectory.append(x)
            assert failed == bool(protocol.failed[i, j]), (i, j)
            if (i, j) == (0, 0):
                assert torch.equal(torch.stack(trajectory), protocol.trajectory)
        assert max_theta == float(protocol.max_abs_theta[i]), i
    assert protocol.failed.any() and not protocol.failed.all()  # both outcomes are compared


def test_a_failed_write_leaves_the_previous_checkpoint_intact(tmp_path, monkeypatch):
    path = tmp_path / "last.pt"
    save_checkpoint(path, {"config": {}, "trainer": {}, "controller": {"w": torch.ones(3)}})

    def crash(obj, f, *a, **k):
        f.write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(ckpt.torch, "save", crash)
    with pytest.raises(OSError):
        save_checkpoint(path, {"config": {}, "trainer": {}, "controller": {"w": torch.zeros(3)}})
    monkeypatch.undo()
    assert torch.equal(load_checkpoint(path)["controller"]["w"], torch.ones(3))
    assert [p.name for p in tmp_path.iterdir()] == ["last.pt"]  # no temporary file left behind


def test_missing_truncated_foreign_and_corrupt_checkpoints_are_one_line_errors(tmp_path, trained):
    _, out, _ = trained
    good = (out / "checkpoints" / "last.pt").read_bytes()
    (tmp_path / "truncated.pt").write_bytes(good[: len(good) // 2])
    (tmp_path / "corrupt.pt").write_bytes(b"\x00garbage" * 100)
    torch.save({"state_dict": torch.ones(2)}, tmp_path / "foreign.pt")
    cases = {
        "missing.pt": "does not exist",
        "truncated.pt": "cannot be read",
        "corrupt.pt": "cannot be read",
        "foreign.pt": "not a slvsc_torch checkpoint",
    }
    for name, phrase in cases.items():
        with pytest.raises(CheckpointError) as info:
            load_checkpoint(tmp_path / name)
        assert phrase in str(info.value) and "\n" not in str(info.value), name
