"""The package metadata: one version, read by setuptools from ``slvsc_torch.__version__``."""

import importlib.metadata
import re
from pathlib import Path

import slvsc_torch

ROOT = Path(__file__).resolve().parents[1]


def test_the_installed_version_is_the_packages_own():
    assert importlib.metadata.version("slvsc_torch") == slvsc_torch.__version__


def test_pyproject_takes_the_version_from_the_package():
    text = (ROOT / "pyproject.toml").read_text()
    assert re.search(r'^dynamic = \["version"\]', text, re.M)
    assert not re.search(r"^version\s*=", text.split("[project]", 1)[1].split("\n[", 1)[0], re.M)


def test_the_changelog_names_the_current_version():
    assert f"## [{slvsc_torch.__version__}]" in (ROOT / "CHANGELOG.md").read_text()
