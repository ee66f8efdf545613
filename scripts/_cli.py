"""Shared helpers of the Hydra entry points: one-line errors and the user's explicit overrides."""

from __future__ import annotations

import sys

from hydra.core.hydra_config import HydraConfig


def explicit_override_keys() -> list[str]:
    """Config keys the user set on the command line (``a.b=1`` -> ``a.b``; ``critic=mlp`` -> ``critic``)."""
    keys = []
    for item in HydraConfig.get().overrides.task:
        key = item.split("=", 1)[0].lstrip("+~")
        if not key.startswith("hydra"):
            keys.append(key)
    return keys


def fail(message: str, code: int = 2) -> None:
    """A user mistake: one line on stderr, non-zero exit, no traceback."""
    print(f"error: {message}", file=sys.stderr)
    sys.exit(code)
