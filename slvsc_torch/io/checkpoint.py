"""Checkpoints: plain-data dicts of tensors, written atomically, loadable with ``weights_only=True``."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import torch

from slvsc_torch.errors import first_line

FORMAT = "slvsc_torch.checkpoint"
VERSION = 2  # 2: one learning engine's state, weights under "controller", their description under "models"


class CheckpointError(ValueError):
    """A checkpoint that cannot be used; the message is one line for the user."""


def save_checkpoint(path: str | Path, payload: dict) -> None:
    """Write ``payload`` to ``path`` atomically: a temporary file in the same folder, then a rename.

    A crash during the write leaves the previous checkpoint at ``path`` intact.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save({"format": FORMAT, "version": VERSION, **payload}, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


REQUIRED = ("config", "trainer", "controller", "models")


def load_checkpoint(
    path: str | Path, map_location: str | torch.device = "cpu", require: tuple[str, ...] = REQUIRED
) -> dict:
    """Load and check a checkpoint; every way it can be unusable is one ``CheckpointError`` line.

    ``require``: the entries the caller needs (a frozen controller needs only ``controller`` and
    ``models``; continuing a run needs all).
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint={str(path)!r} does not exist or is not a file")
    try:
        data = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as exc:  # truncated, corrupt, or not a torch file at all
        reason = first_line(exc)
        raise CheckpointError(
            f"checkpoint={str(path)!r} cannot be read (truncated or corrupt?): {reason[:200]}"
        ) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint={str(path)!r} is not a slvsc_torch checkpoint")
    if data.get("version") != VERSION:
        raise CheckpointError(
            f"checkpoint={str(path)!r} has format version {data.get('version')!r}; "
            f"this slvsc_torch reads version {VERSION} (retrain, or read it with the release that wrote it)"
        )
    for key in require:
        if key not in data:
            raise CheckpointError(f"checkpoint={str(path)!r} is incomplete: no {key!r} entry")
    return data
