"""Every ``python scripts/train.py ...`` command the README prints composes and validates: the README's
commands stay true when a config field or group is renamed. (They are not run here; the quick start's
main job is CI's own first command.)"""

import re
import shlex
from pathlib import Path

import pytest

from slvsc_torch.config import validate
from tests.test_config import composed

README = Path(__file__).resolve().parents[1] / "README.md"


def train_commands() -> list[str]:
    text = README.read_text().replace("\\\n", " ")  # the code blocks' continued lines
    found = re.findall(r"python scripts/train\.py([^`#\n]*)", text)
    return sorted({c.strip() for c in found})


def overrides_of(command: str) -> list[str] | None:
    """One job's overrides: a multirun's first value of each swept key; None for a command that needs
    a file of the user's (a checkpoint path with DATE/TIME, ``--config-dir``), a Hydra plugin group, or
    is elided (``...``)."""
    args = [a for a in shlex.split(command) if a != "-m"]
    if any("DATE" in a or "..." in a or a.startswith(("hydra/", "--")) for a in args):
        return None
    out = []
    for a in args:
        key, _, value = a.partition("=")
        if "," in value and not value.startswith("["):
            value = value.split(",")[0]
        out.append(f"{key}={value}")
    return out


def test_the_readme_prints_train_commands():
    assert len(train_commands()) >= 15  # the quick start, the results table and "Using it"


@pytest.mark.parametrize("command", train_commands())
def test_each_readme_train_command_composes_and_validates(command):
    overrides = overrides_of(command)
    if overrides is None:
        pytest.skip("needs a file of the user's or a Hydra plugin, or is elided")
    validate(composed(overrides))
