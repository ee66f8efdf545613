"""A frozen controller as one file that runs without slvsc_torch: a ``torch.export`` program.

    from slvsc_torch import load_controller
    from slvsc_torch.io.export import export_controller

    export_controller(load_controller("outputs/DATE/TIME/checkpoints/last.pt", learner=3), "ctrl.pt2")

and, wherever torch alone is installed::

    policy = torch.export.load("ctrl.pt2").module()
    force = policy(x)  # x (B, 4) -> force (B, 1) in newtons, B any batch size

The program is ``torch.export.export`` of the ``FrozenController`` module with a dynamic batch
dimension, saved by ``torch.export.save``; a description (state order, dtype, input limits, learner,
checkpoint) rides along as the extra file ``slvsc_torch.json``. Where ``torch.export`` cannot capture
a model, the file is TorchScript (``torch.jit.trace``) instead, loaded with ``torch.jit.load(path)``;
``export_controller`` says which one it wrote.
"""

from __future__ import annotations

import copy
import json
import os
import tempfile
import warnings
import zipfile
from pathlib import Path

import torch
from torch import nn

from slvsc_torch.control.controller import FrozenController, SelfLearningController
from slvsc_torch.errors import first_line

META_NAME = "slvsc_torch.json"
TORCH_EXPORT, TORCHSCRIPT = "torch.export", "torchscript"


class ExportError(ValueError):
    """A controller or an output path that cannot be exported; the message is one line for the user."""


def _dtype(controller: SelfLearningController) -> torch.dtype:
    for tensor in (*controller.parameters(), *controller.buffers()):
        if tensor.is_floating_point():
            return tensor.dtype
    return torch.float32


def export_controller(
    frozen: FrozenController,
    path: str | os.PathLike,
    *,
    method: str = "auto",
    metadata: dict | None = None,
) -> str:
    """Write ``frozen`` to ``path`` as one self-contained file; return the format written.

    Args:
        frozen: one learner's controller (``slvsc_torch.load_controller(path, learner=i)``).
        path: the output file (``.pt2`` by convention); written atomically, parent folders created.
        method: ``"auto"`` (``torch.export``, TorchScript if that fails, with a warning),
            ``"torch.export"`` or ``"torchscript"``.
        metadata: extra JSON-able entries for the description file.

    Returns ``"torch.export"`` (load with ``torch.export.load(path).module()``) or ``"torchscript"``
    (load with ``torch.jit.load(path)``).
    """
    if method not in ("auto", TORCH_EXPORT, TORCHSCRIPT):
        raise ExportError(f"method={method!r} is not known; allowed: ['auto', 'torch.export', 'torchscript']")
    controller = frozen.controller if isinstance(frozen, FrozenController) else frozen
    if controller.n_learners != 1:
        raise ExportError(
            f"a frozen controller holds one learner, got {controller.n_learners}; use select(i)"
        )
    policy = FrozenController(copy.deepcopy(controller).cpu())
    dtype = _dtype(controller)
    state_dim = 2 * controller.delta.numel()
    example = torch.zeros(2, state_dim, dtype=dtype)
    with torch.no_grad():
        n_inputs = policy(example).shape[-1]
    meta = {
        "format": "slvsc_torch frozen controller",
        "input": f"x (B, {state_dim}): plant state (q, q'), the cart-pole's (theta, y, theta', y')",
        "dtype": str(dtype).removeprefix("torch."),
        "output": f"force (B, {n_inputs}) in the plant's units (newtons for the cart-pole)",
        "input_limits": getattr(controller.output_map, "limits", None),  # Omega = prod_i {-F_i, +F_i}
        "torch": torch.__version__,
        **(metadata or {}),
    }

    path = Path(path)
    if path.is_dir():
        raise ExportError(f"out={str(path)!r} is a directory; give a file name such as controller.pt2")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        # a private folder beside the target, so that the archive's inner folder is named like the file
        tmp_dir = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    except OSError as exc:
        raise ExportError(f"out={str(path)!r} cannot be written: {exc.strerror or exc}") from None
    tmp = tmp_dir / path.name
    try:
        program, why = _capture(policy, example) if method != TORCHSCRIPT else (None, None)
        if program is None and method == TORCH_EXPORT:
            raise ExportError(f"torch.export cannot capture this controller: {why}")
        if program is None and method == "auto":
            warnings.warn(
                f"torch.export failed ({why}); writing TorchScript instead (load with torch.jit.load)",
                stacklevel=2,
            )
        if program is not None:
            meta["load"] = "torch.export.load(path).module()"
            torch.export.save(program, tmp, extra_files={META_NAME: json.dumps(meta)})
        else:
            meta["load"] = "torch.jit.load(path)"
            with warnings.catch_warnings():
                # TracerWarnings about constants (Omega, the weights: fixed) and TorchScript's deprecation
                warnings.simplefilter("ignore")
                traced = torch.jit.trace(policy, (example,), check_trace=False)
                torch.jit.save(traced, tmp, _extra_files={META_NAME: json.dumps(meta)})
        os.replace(tmp, path)
    except OSError as exc:
        raise ExportError(f"out={str(path)!r} cannot be written: {exc.strerror or exc}") from None
    finally:
        tmp.unlink(missing_ok=True)
        tmp_dir.rmdir()
    return TORCH_EXPORT if program is not None else TORCHSCRIPT


def _capture(
    policy: FrozenController, example: torch.Tensor
) -> tuple[torch.export.ExportedProgram | None, str]:
    """``torch.export`` of ``policy`` with a dynamic batch dimension, or None and the reason."""
    try:
        # under no_grad the controller's own no_grad is a no-op and leaves no grad-mode node in the graph
        # (such a node does not survive torch.export.save/load in torch 2.13)
        with torch.no_grad():
            program = torch.export.export(
                policy, (example,), dynamic_shapes={"x": {0: torch.export.Dim("batch", min=1)}}
            )
    except Exception as exc:  # any failure to capture: the caller falls back to TorchScript or says why
        return None, first_line(exc, 200)
    return program, ""


def load_exported(path: str | os.PathLike) -> tuple[nn.Module, dict]:
    """The exported ``x -> force`` module and its description, whichever format the file holds.

    Needs only torch; a file written by ``export_controller`` is read without slvsc_torch too, with
    ``torch.export.load(path).module()`` or ``torch.jit.load(path)``.
    """
    extra = {META_NAME: ""}
    with zipfile.ZipFile(path) as archive:
        is_program = any(name.rsplit("/", 1)[-1] == "archive_format" for name in archive.namelist())
    if is_program:
        module = torch.export.load(path, extra_files=extra).module()
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # TorchScript is deprecated in torch 2.13
            module = torch.jit.load(path, _extra_files=extra)
    return module, json.loads(extra[META_NAME] or "{}")
