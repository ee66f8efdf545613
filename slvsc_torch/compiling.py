"""``torch.compile`` of a step function, the one way the package compiles.

Dynamo keeps one cache per code object, with a limit on its entries (8 by default), and
``fullgraph=True`` turns the next recompile into an error. Every ``Trainer`` and every evaluation
builds its step as a closure of the same code, so the ninth one in a process would fail. Each call of
``compile_step`` therefore compiles a private copy of the function (same code, its own code object),
whose cache lives and dies with it; inductor's on-disk cache still makes a second compile of the same
graph take about a second instead of tens.
"""

from __future__ import annotations

import itertools
import types
from collections.abc import Callable

import torch

_copies = itertools.count()


def compile_step(fn: Callable) -> Callable:
    """``torch.compile(fn, fullgraph=True, dynamic=False)`` on a private copy of ``fn``."""
    code = fn.__code__.replace(co_name=f"{fn.__code__.co_name}_{next(_copies)}")
    copy = types.FunctionType(code, fn.__globals__, code.co_name, fn.__defaults__, fn.__closure__)
    return torch.compile(copy, fullgraph=True, dynamic=False)
