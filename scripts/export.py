"""Export one learner's frozen controller to a file that runs with torch alone (no slvsc_torch).

    python scripts/export.py checkpoint=outputs/DATE/TIME/checkpoints/last.pt learner=3 out=ctrl.pt2

    # anywhere torch is installed:
    policy = torch.export.load("ctrl.pt2").module()
    force = policy(x)   # x (B, 4) plant states (theta, y, theta', y') -> force (B, 1) in newtons

Arguments are ``key=value`` like the Hydra scripts': ``checkpoint`` (required), ``learner`` (default 0),
``out`` (default ``controller.pt2``), ``method`` (``auto``: torch.export, TorchScript where that fails;
or ``torch.export``, ``torchscript``). Prints what it wrote as JSON on stdout and one line on stderr; a
bad argument, checkpoint, learner or output path stops it with one ``error:`` line and exit code 2.
"""

from __future__ import annotations

import json
import sys

from slvsc_torch import load_controller
from slvsc_torch.cli import fail
from slvsc_torch.io.checkpoint import CheckpointError
from slvsc_torch.io.export import ExportError, export_controller

DEFAULTS = {"checkpoint": None, "learner": "0", "out": "controller.pt2", "method": "auto"}


def parse(argv: list[str]) -> dict:
    args = dict(DEFAULTS)
    for item in argv:
        key, sep, value = item.partition("=")
        if not sep or key not in DEFAULTS:
            fail(f"argument {item!r} is not known; allowed: {', '.join(k + '=...' for k in DEFAULTS)}")
        args[key] = value
    if not args["checkpoint"]:
        fail("checkpoint=PATH is required: the last.pt file of a run")
    try:
        args["learner"] = int(args["learner"])
    except ValueError:
        fail(f"learner={args['learner']!r} is not allowed; give a learner index, an integer >= 0")
    if not args["out"]:
        fail("out= is empty; give the file to write, e.g. out=controller.pt2")
    return args


def main(argv: list[str]) -> None:
    args = parse(argv)
    try:
        frozen = load_controller(args["checkpoint"], learner=args["learner"])
    except (CheckpointError, ValueError) as exc:
        fail(str(exc))
    try:
        written = export_controller(
            frozen,
            args["out"],
            method=args["method"],
            metadata={"learner": args["learner"], "checkpoint": str(args["checkpoint"])},
        )
    except ExportError as exc:
        fail(str(exc))
    load = (
        f"torch.export.load({args['out']!r}).module()"
        if written == "torch.export"
        else f"torch.jit.load({args['out']!r})"
    )
    print(json.dumps({"out": args["out"], "format": written, "learner": args["learner"], "load": load}))
    print(f"learner {args['learner']} -> {args['out']} ({written}); load with {load}", file=sys.stderr)


if __name__ == "__main__":
    main(sys.argv[1:])
