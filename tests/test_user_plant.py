"""A user's own plant needs no edit of the package: a two-actuator Euler-Lagrange plant, written here
(not in ``slvsc_torch``), learns and is evaluated end to end, from the command line through
``--config-dir`` and ``_target_``, and from Python."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import torch

import slvsc_torch
from slvsc_torch.config import validate
from slvsc_torch.io.checkpoint import load_checkpoint

ROOT = Path(__file__).resolve().parents[1]

MODULE = '''
import torch
from torch import nn

from slvsc_torch.control.batched import LearnerModule, per_learner
from slvsc_torch.plants import EulerLagrangePlant


class CubicCritic(LearnerModule):
    """A user's own critic: J = W . [f, f u_1, ..., f u_m] with f = (1, z, (a z)^3)."""

    obs = "s"

    def __init__(self, n_learners, dim, n_inputs=1, a=0.5):
        super().__init__(n_learners, dim=dim, n_inputs=n_inputs, a=a)
        self.a = a
        self.W = nn.Parameter(torch.zeros(n_learners, (1 + 2 * dim) * (1 + n_inputs)))

    def forward(self, z, u):
        f = torch.cat((torch.ones_like(z[..., :1]), z, (self.a * z) ** 3), dim=-1)
        phi = torch.cat((f, (f.unsqueeze(-1) * u.unsqueeze(-2)).flatten(-2)), dim=-1)
        return (phi * per_learner(self.W, phi)).sum(-1)


class TwoMasses(EulerLagrangePlant):
    """Two unit masses on springs, each pushed by its own bang-bang actuator (n = m = 2):
    D = diag(m1, m2), C = diag(b, b), phi = k q, u = a."""

    n_coords = 2
    state_names = ("q1", "q2", "q1_dot", "q2_dot")
    input_limits = (2.0, 3.0)
    failure_limits = (1.0, 1.0, None, None)
    init_half_width = (0.3, 0.3, 0.0, 0.0)
    target_band = (0.2, None)

    def __init__(self, m1=1.0, m2=1.5, b=0.1, k=1.0, tau=0.02, **kwargs):
        super().__init__(tau=tau, **kwargs)
        self.m1, self.m2, self.b, self.k = m1, m2, b, k
        self.check_spec()

    @property
    def input_matrix(self):
        return torch.eye(2, dtype=torch.float64)

    def mass_matrix(self, q):
        d = torch.tensor([self.m1, self.m2], dtype=q.dtype, device=q.device)
        return torch.diag_embed(d.expand_as(q))

    def coriolis_matrix(self, q, qd):
        return torch.diag_embed(torch.full_like(qd, self.b))

    def potential_forces(self, q):
        return self.k * q
'''

QUICK = ["learners=4", "learn_s=0.6", "eval.episodes=2", "eval.episode_s=1.0", "eval.settle_s=0.5"]
QUICK += ["log.progress=false", "checkpoint.every_s=0.2", "surface.delta=[1.0,1.0]"]


@pytest.fixture(scope="module")
def user_files(tmp_path_factory):
    root = tmp_path_factory.mktemp("user")
    (root / "my_plants.py").write_text(textwrap.dedent(MODULE))
    (root / "my_conf" / "plant").mkdir(parents=True)
    (root / "my_conf" / "plant" / "two_masses.yaml").write_text("_target_: my_plants.TwoMasses\nm2: 2.0\n")
    return root


def test_a_user_plant_selected_with_config_dir_learns_and_is_evaluated(user_files, tmp_path):
    env = {"PYTHONPATH": str(user_files), "PATH": "/usr/bin:/bin"}
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "train.py"), "--config-dir", str(user_files / "my_conf"),
         "plant=two_masses", *QUICK, f"hydra.run.dir={tmp_path}"],
        capture_output=True, text=True, cwd=ROOT, env=env, timeout=240,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = json.loads(proc.stdout.strip().splitlines()[-1])
    assert metrics["n_learners"] == 4 and "final_abs_q1_max" in metrics  # the spec's checked coordinate
    assert (tmp_path / "states.png").is_file()
    data = load_checkpoint(tmp_path / "checkpoints" / "last.pt")
    assert data["config"]["plant"] == {"_target_": "my_plants.TwoMasses", "m2": 2.0}
    assert data["trainer"]["params"]["actor"]["W"].shape == (4, 2, 2)  # one switching law per actuator
    # the frozen controller needs only the checkpoint: two forces, each in its own {-F_i, +F_i}
    sys.path.insert(0, str(user_files))
    try:
        frozen = slvsc_torch.load_controller(tmp_path / "checkpoints" / "last.pt", learner=1)
    finally:
        sys.path.remove(str(user_files))
    u = frozen(0.3 * torch.randn(100, 4))
    assert u.shape == (100, 2)
    assert set(u[:, 0].abs().tolist()) == {2.0} and set(u[:, 1].abs().tolist()) == {3.0}


def test_a_user_plant_works_from_python(user_files, tmp_path, monkeypatch):
    from slvsc_torch.config import to_dict
    from slvsc_torch.runner import train
    from tests.conftest import small_config

    monkeypatch.syspath_prepend(str(user_files))
    data = to_dict(small_config())
    data["plant"] = {"_target_": "my_plants.TwoMasses", "input_limits": [1.0, 1.0]}
    data["surface"]["delta"] = [1.0, 1.0]
    metrics = train(validate(data), tmp_path)
    assert 0.0 <= metrics["success_rate"] <= 1.0 and metrics["learn_steps"] == 20
    trajectory = load_checkpoint(tmp_path / "checkpoints" / "last.pt")["trajectory"]
    assert trajectory.shape == (21, 4) and torch.isfinite(trajectory).all()


def test_a_users_own_critic_module_learns_through_the_same_engine(user_files, tmp_path, monkeypatch):
    from slvsc_torch.build import build_controller
    from slvsc_torch.config import to_dict
    from slvsc_torch.runner import train
    from tests.conftest import small_config

    monkeypatch.syspath_prepend(str(user_files))
    data = to_dict(small_config(learn_s=1.0))
    data["plant"] = {"_target_": "my_plants.TwoMasses"}
    data["surface"]["delta"] = [1.0, 1.0]
    data["critic"]["model"] = {"_target_": "my_plants.CubicCritic", "a": 0.7}
    cfg = validate(data)
    train(cfg, tmp_path)
    ck = load_checkpoint(tmp_path / "checkpoints" / "last.pt")
    assert ck["models"]["critic"] == {"_target_": "my_plants.CubicCritic", "dim": 2, "n_inputs": 2, "a": 0.7}
    initial = build_controller(cfg).critic.W
    learned = ck["controller"]["critic.W"]
    assert learned.shape == initial.shape == (4, 15)
    assert (learned != initial).any(-1).all()  # every learner's critic moved by Eq. (16)
    frozen = slvsc_torch.load_controller(tmp_path / "checkpoints" / "last.pt", learner=3)
    assert frozen(torch.zeros(7, 4)).shape == (7, 2)
