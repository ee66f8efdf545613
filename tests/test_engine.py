"""``engine=fused`` (and ``fused_compiled``) runs give ``engine=autograd``'s run to round-off."""

from __future__ import annotations

import pytest
import torch
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from slvsc_torch.config import ConfigError
from slvsc_torch.io.checkpoint import load_checkpoint
from slvsc_torch.runner import train
from tests.conftest import small_config

# Whole runs of many steps: a little looser than tests/test_fused.py's per-step tolerances.
TOL = {"float32": {"rtol": 1e-5, "atol": 1e-6}, "float64": {"rtol": 1e-9, "atol": 1e-11}}
SAME = ("success_rate", "failures_mean", "learn_steps", "diverged")


def run(tmp_path, name, **overrides):
    out = tmp_path / name
    metrics = train(small_config(**overrides), out)
    return metrics, load_checkpoint(out / "checkpoints" / "last.pt"), out


def assert_same_run(a, b, dtype):
    (ma, ca, out_a), (mb, cb, out_b) = a, b
    assert {k: ma[k] for k in SAME} == {k: mb[k] for k in SAME}
    theta = torch.tensor([ma["final_abs_theta_max"], mb["final_abs_theta_max"]], dtype=torch.float64)
    assert torch.allclose(theta[0], theta[1], **TOL[dtype])
    ta, tb = ca["trainer"], cb["trainer"]
    assert ta["step_count"] == tb["step_count"] and torch.equal(ta["failures"], tb["failures"])
    assert torch.equal(ta["adhdp"]["diverged"], tb["adhdp"]["diverged"])
    assert torch.allclose(ta["x"], tb["x"], **TOL[dtype])
    for name, w in ta["controller"].items():
        other = tb["controller"][name]
        assert w.dtype == other.dtype and torch.allclose(w, other, **TOL[dtype]), name
    assert torch.allclose(ca["trajectory"], cb["trajectory"], **TOL[dtype])  # learner 0 (states.png)
    return out_a, out_b


def scalars(out, tag):
    ea = EventAccumulator(str(out / "tensorboard"), size_guidance={"scalars": 0})
    ea.Reload()
    return [(e.step, e.value) for e in ea.Scalars(tag)]


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_a_fused_run_ends_where_the_autograd_run_ends(tmp_path, dtype):
    kw = {"learners": 8, "learn_s": 2.0, "dtype": dtype}
    a = run(tmp_path, "autograd", engine="autograd", **kw)
    b = run(tmp_path, "fused", engine="fused", **kw)
    assert a[0]["failures_mean"] > 0  # restarts were exercised
    out_a, out_b = assert_same_run(a, b, dtype)
    for tag in ("losses/e_c_mean", "charts/failures_mean", "state/theta_learner0"):  # record=True steps
        sa, sb = scalars(out_a, tag), scalars(out_b, tag)
        assert [s for s, _ in sa] == [s for s, _ in sb] and len(sa) == 20
        assert [v for _, v in sb] == pytest.approx([v for _, v in sa], rel=1e-4, abs=1e-5), tag


@pytest.mark.parametrize(("first", "then"), [("fused", "autograd"), ("autograd", "fused")])
def test_a_checkpoint_of_one_engine_resumes_with_the_other(tmp_path, first, then):
    full = run(tmp_path, "full", engine=then, learn_s=0.8)
    run(tmp_path, "half", engine=first, learn_s=0.4)
    half = str(tmp_path / "half" / "checkpoints" / "last.pt")
    resumed = run(tmp_path, "resumed", engine=then, learn_s=0.8, resume=half)
    assert resumed[0]["learn_steps"] == 40
    assert_same_run(full, resumed, "float32")


@pytest.mark.parametrize("engine", ["fused", "fused_compiled"])
def test_a_configuration_the_fused_step_does_not_cover_is_one_line_naming_the_way_out(tmp_path, engine):
    with pytest.raises(ConfigError) as info:
        train(small_config(engine=engine, **{"critic.rule": "rls"}), tmp_path / "run")
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"engine={engine!r} is not allowed")
    assert "critic_rule='rls'" in message and "engine='autograd' covers it" in message
    assert not (tmp_path / "run").exists()  # refused before any work


@pytest.mark.slow
def test_a_compiled_fused_run_ends_where_the_autograd_run_ends(tmp_path):
    kw = {"learners": 16, "learn_s": 1.0}
    assert_same_run(
        run(tmp_path, "autograd", engine="autograd", **kw),
        run(tmp_path, "compiled", engine="fused_compiled", **kw),
        "float32",
    )
