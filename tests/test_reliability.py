"""Nothing lost on interruption, faults contained, sweeps on existing launchers (issue: reliability)."""

import json
import signal
import subprocess
import sys
import time

import pytest
import torch
from hydra import compose, initialize_config_dir

from slvsc_torch.cli import parallel_threads_error
from slvsc_torch.io.checkpoint import load_checkpoint
from slvsc_torch.runner import train
from tests.conftest import small_config
from tests.test_adhdp import trainer
from tests.test_runs import QUICK, ROOT, run_script

LEARN_S = 20.0  # 1000 steps: the kill, 0.3 s after the first checkpoint (step 25), lands mid-run
LONG = [
    "learners=8",
    f"learn_s={LEARN_S}",
    "checkpoint.every_s=0.5",
    "eval.episodes=1",
    "eval.episode_s=1.0",
    "eval.settle_s=0.5",
    "log.every_steps=50",
]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run both kill tests compare with (computed once)."""
    tmp_path = tmp_path_factory.mktemp("uninterrupted")
    cfg = small_config(
        learners=8,
        learn_s=LEARN_S,
        **{
            "checkpoint.every_s": 0.5,
            "eval.episodes": 1,
            "eval.episode_s": 1.0,
            "eval.settle_s": 0.5,
            "log.every_steps": 50,
        },
    )
    metrics = train(cfg, tmp_path / "reference")
    return load_checkpoint(tmp_path / "reference" / "checkpoints" / "last.pt"), metrics


def start_and_kill(tmp_path, sig):
    out = tmp_path / "killed"
    proc = subprocess.Popen(
        [sys.executable, str(ROOT / "scripts" / "train.py"), *LONG, f"hydra.run.dir={out}"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    ckpt = out / "checkpoints" / "last.pt"
    deadline = time.time() + 120
    while not ckpt.exists() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err, ckpt


def resume_and_compare(tmp_path, ckpt, reference):
    saved_step = load_checkpoint(ckpt)["step"]
    assert 0 < saved_step < round(LEARN_S / 0.02), "the kill should land mid-run"
    out = tmp_path / "resumed"
    run_script("train.py", f"resume={ckpt}", f"hydra.run.dir={out}")
    ref, ref_metrics = reference
    got = load_checkpoint(out / "checkpoints" / "last.pt")
    for key, value in ref["controller"].items():
        assert torch.equal(value, got["controller"][key]), key
    assert torch.equal(ref["trainer"]["x"], got["trainer"]["x"])
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("success_rate", "failures_mean", "final_abs_theta_max", "learn_steps", "diverged"):
        assert metrics[key] == ref_metrics[key], key


def test_sigterm_writes_a_final_checkpoint_exits_cleanly_and_resumes_bit_for_bit(tmp_path, reference):
    code, err, ckpt = start_and_kill(tmp_path, signal.SIGTERM)
    assert code == 128 + signal.SIGTERM
    assert "Traceback" not in err and "interrupted by SIGTERM" in err
    resume_and_compare(tmp_path, ckpt, reference)


@pytest.mark.slow  # a subprocess run; the SIGTERM test above covers the resume in the default run
def test_after_kill_9_resume_continues_from_the_last_periodic_checkpoint_bit_for_bit(tmp_path, reference):
    code, _, ckpt = start_and_kill(tmp_path, signal.SIGKILL)
    assert code == -signal.SIGKILL
    assert [p.name for p in ckpt.parent.iterdir()] == ["last.pt"] or ckpt.is_file()
    resume_and_compare(tmp_path, ckpt, reference)


def test_a_non_finite_plant_state_is_a_failure_that_restarts_the_trial_and_spares_the_weights():
    t = trainer(3)
    t.x[1, 2] = float("inf")
    t.learn_step()
    assert t.failures.tolist() == [0, 1, 0]
    assert torch.isfinite(t.x).all()
    ctrl = t.write_back()  # the learned weights, as the checkpoint and the evaluation see them
    assert torch.isfinite(ctrl.critic.W).all() and torch.isfinite(ctrl.actor.W).all()
    assert not t.diverged.any()


@pytest.mark.parametrize(("lr_critic", "diverging"), [(0.03, "none"), (1e3, "all")])
def test_diverged_learners_are_counted_in_metrics_and_keep_finite_weights(tmp_path, lr_critic, diverging):
    # a critic step size of 1e3 drives every learner's critic weights past float32 within a few steps
    cfg = small_config(lr_critic=lr_critic)
    metrics = train(cfg, tmp_path)
    assert metrics["diverged"] == {"none": 0, "all": cfg.learners}[diverging]
    assert json.loads((tmp_path / "metrics.json").read_text())["diverged"] == metrics["diverged"]
    weights = load_checkpoint(tmp_path / "checkpoints" / "last.pt")["controller"]
    assert all(torch.isfinite(w).all() for w in weights.values())  # the guard keeps the last finite ones
    assert 0.0 <= metrics["success_rate"] <= 1.0  # the evaluation still runs on the kept weights


@pytest.mark.slow  # two subprocess jobs (about 10 s); tests/test_runs.py runs the basic launcher's sweep
def test_joblib_launcher_runs_a_two_job_sweep_with_one_metrics_file_each(tmp_path):
    sweep = tmp_path / "sweep"
    run_script(
        "train.py",
        "-m",
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
        "threads=1",
        *QUICK,
        "seed=0,1",
        f"hydra.sweep.dir={sweep}",
    )
    assert len(list(sweep.glob("*/metrics.json"))) == 2
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "collect.py"), str(sweep)],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "seed=0" in proc.stdout and "seed=1" in proc.stdout
    assert (sweep / "summary.csv").read_text().count("\n") == 3


@pytest.mark.parametrize(
    ("n_jobs", "threads", "cores", "refused"),
    [
        (2, 1, 2, False),
        (-1, 1, 2, False),
        (2, 2, 2, True),
        (-1, 2, 2, True),
        (4, 1, 2, True),
        (1, 2, 2, False),
    ],
)
def test_joblib_sweep_refuses_more_jobs_times_threads_than_cores(n_jobs, threads, cores, refused):
    joblib = {
        "_target_": "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher",
        "n_jobs": n_jobs,
    }
    message = parallel_threads_error(True, joblib, threads, cores)
    assert (message is not None) == refused
    if refused:
        assert "jobs x threads must be <=" in message and "\n" not in message
    assert parallel_threads_error(False, joblib, 8, 2) is None  # a single run is not a sweep


def test_collect_names_each_plants_own_coordinates(tmp_path):
    """A sweep over plants gets every plant's per-coordinate column, named by its spec, and no
    cart-pole column it did not produce."""
    for job, metrics in {
        "0": {"success_rate": 0.9, "final_abs_theta_max": 0.03},
        "1": {"success_rate": 0.5, "final_abs_theta1_max": 0.2, "final_abs_theta2_max": 0.1},
    }.items():
        (tmp_path / job).mkdir()
        (tmp_path / job / "metrics.json").write_text(json.dumps(metrics))
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "collect.py"), str(tmp_path)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    lines = proc.stdout.splitlines()
    header, arm_row = lines[0], lines[3]
    assert "final_abs_theta_max | final_abs_theta1_max | final_abs_theta2_max" in header
    assert "| 0.2 | 0.1 |" in arm_row


def test_collect_reports_a_folder_that_is_not_a_sweep(tmp_path):
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "collect.py"), str(tmp_path)], capture_output=True, text=True
    )
    assert proc.returncode == 2 and "holds no */metrics.json" in proc.stderr


def test_slurm_launcher_config_composes():
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose(
            config_name="config", overrides=["hydra/launcher=slurm", "threads=4"], return_hydra_config=True
        )
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("SlurmLauncher")
    assert launcher.cpus_per_task == 4 and launcher.tasks_per_node == 1


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_learning_runs_on_cuda_and_matches_cpu_statistically(tmp_path):
    cpu = train(small_config(learners=64), tmp_path / "cpu")
    gpu = train(small_config(learners=64, device="cuda"), tmp_path / "cuda")
    assert gpu["learn_steps"] == cpu["learn_steps"]
    assert abs(gpu["failures_mean"] - cpu["failures_mean"]) < 1.0
