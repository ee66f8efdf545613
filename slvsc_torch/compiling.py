"""Compiling a step function, the one way the package compiles its learning and evaluation steps
(``plants/compiled.py`` compiles a bare plant step for the plant benchmark, with the options the
bench asks for).

``compile_step`` compiles ahead of time (``SavedStep``): dynamo traces the step once, on a private
copy of its code (dynamo keeps one cache per code object with a recompile limit, and every
``Trainer`` and evaluation builds its step from the same code), and lifts the tensors the step closes
over into inputs, recording where each came from; ``make_fx`` turns that graph into a plain aten graph
(``torch.func.grad`` and the ``while_loop`` bodies included), ``torch.export`` and AOTInductor compile
it into a package in inductor's cache folder. A later process loads the package with AOTInductor's
C++ loader and runs it without dynamo or inductor (docs/speed.md: about 0.02 s for both steps of
the default run, where dynamo's trace took about 7 s).

Two keys find a package. The graph's own (its code, its constants' values, the inputs' signature)
saves the compile when the same graph is traced again. The caller's ``share`` key (the config's
``build.graph_key``) saves the trace too: the package is served without looking at the graph, so
the key must cover everything that enters the graph as a Python value (models, plant structure,
which options are on, the surface, the dtype, the learner count); the inputs' signature, the source
files of the package and of the step's objects, torch's version, the options, the thread count and
the CPU are added to it. Everything that differs between steps of one key must reach the graph as a
tensor (the seed, the float settings, the plant's parameters, the weights), which is how the steps
are written; the tensors the step closes over are read from the live step at every call. A missing,
torn or mismatched package is never run: the step is traced and compiled again.

Two inductor options apply to every compiled step (``OPTIONS``; ``scripts/bench/bench_learn.py``
measures them, docs/speed.md has the figures; both are no-ops on CUDA):

- ``cpp.enable_tiling_heuristics=False``: the step reads its small trailing axes (a state's 4
  components, 2 sliding variables) with a stride, and the heuristic then declines to vectorize the
  loop; turned off, inductor emits gathered SIMD loads.
- ``cpp_wrapper=True``: the code that calls the kernels and allocates their buffers is C++, not
  Python. The learning step loops inside one call (``Trainer``), and with a Python wrapper each
  pass of that loop costs more Python than the kernel's own time at a few learners. (AOTInductor's
  code is C++ whatever it says; it stays in the keys and in ``plants/compiled.py``'s benchmarks.)
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import inspect
import itertools
import json
import os
import sys
import tempfile
import types
import warnings
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch._higher_order_ops import while_loop
from torch.utils import _pytree as pytree

_copies = itertools.count()


OPTIONS = {"cpp.enable_tiling_heuristics": False, "cpp_wrapper": True}


def loop(cond: Callable, body: Callable, carry: tuple, compiled: bool) -> tuple:
    """``while cond(*carry): carry = body(*carry)``: a Python loop when eager, torch's ``while_loop``
    when ``compiled`` (one loop in the graph rather than one copy of the body per pass, and one graph
    for every trip count). ``body`` returns a carry of the same structure; compiled, every element is a
    tensor of fixed shape and ``cond`` returns a 0-d bool tensor."""
    if compiled:
        return tuple(while_loop(cond, body, tuple(carry)))
    while bool(cond(*carry)):
        carry = body(*carry)
    return tuple(carry)


FORMAT = 1  # of the saved steps (``SavedStep``): a new layout makes every older one a miss


def compile_step(fn: Callable, share: Hashable | None = None) -> Callable:
    """``fn`` compiled ahead of time (``SavedStep``): a step of ``share``'s key whose compiled form
    inductor's cache folder holds is loaded and run without dynamo; any other is traced once, compiled
    and, with a ``share``, saved for the next process."""
    return SavedStep(fn, share)


def private_copy(fn: Callable) -> types.FunctionType:
    """``fn`` (same closure) with a code object of its own, so that dynamo traces and caches it apart."""
    code = fn.__code__.replace(co_name=f"{fn.__code__.co_name}_{next(_copies)}")
    return types.FunctionType(code, fn.__globals__, code.co_name, fn.__defaults__, fn.__closure__)


_CACHE_DIR_UTILS = "_slvsc_torch_cache_dir_utils"  # torch's cache_dir_utils, read from its file


def inductor_cache_dir() -> Path:
    """Inductor's cache folder, by torch's own ``cache_dir()``: its module is read from its file, so
    that a warm run, which loads its saved steps and compiles nothing, does not import the
    ``torch._inductor`` package (about 1.2 s, dynamo with it; docs/speed.md)."""
    module = sys.modules.get("torch._inductor.runtime.cache_dir_utils") or sys.modules.get(_CACHE_DIR_UTILS)
    if module is None:  # read once a process, then found under its own name
        path = Path(torch.__file__).parent / "_inductor" / "runtime" / "cache_dir_utils.py"
        spec = importlib.util.spec_from_file_location(_CACHE_DIR_UTILS, path)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        sys.modules[_CACHE_DIR_UTILS] = module
    return Path(module.cache_dir())


def compiled_marker(key: dict) -> Path:
    """The file that says a compile of the graphs described by ``key`` completed, in inductor's cache
    folder (so that clearing the cache clears it too); keyed also by torch's version, the options
    and the thread count, which change the generated code."""
    full = {"key": key, "torch": torch.__version__, "options": OPTIONS, "threads": torch.get_num_threads()}
    digest = hashlib.sha256(json.dumps(full, sort_keys=True, default=str).encode()).hexdigest()[:32]
    return inductor_cache_dir() / "slvsc_torch" / f"{digest}.compiled"


# --- the saved step ---------------------------------------------------------------------------------
_loaded: dict[str, _Plan] = {}  # digest -> the step loaded in this process (steps alike share it)
_fingerprints: dict[str, str] = {}  # a source file -> the sha256 of its text


@dataclass
class _Plan:
    """A compiled step and how to feed it: ``sources`` say where each of its inputs is found (the
    step's arguments and the tensors its closure reads, as dynamo lifted them), ``outputs`` which of
    its flat outputs each leaf of the step's result is, ``out_spec`` that result's structure."""

    run: Callable[[list[torch.Tensor]], list[torch.Tensor]]
    sources: list[list]  # each a path: ["local", name], then ["attr", name] / ["item", key] steps
    outputs: list[int]
    out_spec: Any


class SavedStep:
    """``fn(*args)`` through a compiled form of its graph for each signature of its tensor
    arguments (shapes, strides, dtypes, devices: ``dynamic=False``).

    With a ``share`` key, the compiled form is an AOTInductor package in inductor's cache folder,
    keyed by ``share`` (what the graph depends on beyond the tensors' values: the config's
    ``graph_key``), the signature, the source files of the package and of the objects the step closes
    over, torch's version, the options, the thread count and the CPU; a process that finds it loads
    it (a shared library: no dynamo, no inductor) and runs it. A missing, unreadable or mismatched
    package is never run: the step is traced and compiled again, and the new package replaces it.
    Without a ``share``, the compiled form lives in this object only.

    A miss traces the step with dynamo (which lifts the tensors the step closes over into graph
    inputs and records where each came from), turns dynamo's graph into a plain aten graph
    (``make_fx``: ``torch.func.grad`` and ``while_loop`` bodies included), exports it and compiles it
    with AOTInductor; the trace process runs the package it wrote, so that a warm process and the one
    that compiled get the same bits (tests/test_saved_step.py)."""

    def __init__(self, fn: Callable, share: Hashable | None = None) -> None:
        self.fn, self.share = fn, share
        self._plans: dict[tuple, _Plan] = {}
        self.loaded_from_disk = False  # whether the last plan made came from a saved package

    def __call__(self, *args: Any) -> Any:
        signature = _signature(args)
        plan = self._plans.get(signature)
        if plan is None:
            plan = self._plans[signature] = self._plan(args, signature)
        f_locals = _frame_locals(self.fn, args)
        out = plan.run([_resolve(f_locals, path) for path in plan.sources])
        return pytree.tree_unflatten([out[i] for i in plan.outputs], plan.out_spec)

    def _plan(self, args: tuple, signature: tuple) -> _Plan:
        digest = None if self.share is None else _digest(self.fn, self.share, signature)
        plan = None if digest is None else _loaded.get(digest)
        if plan is None and digest is not None:
            plan = _load(saved_steps_dir() / f"{digest}.json")
            self.loaded_from_disk = plan is not None
        if plan is None:
            plan = _trace_and_compile(self.fn, args, digest)
        if digest is not None:
            _loaded[digest] = plan
        return plan


def saved_steps_dir() -> Path:
    return inductor_cache_dir() / "slvsc_torch" / "steps"


def _signature(args: tuple) -> tuple:
    """What a graph traced on ``args`` assumes of them: each tensor's shape, strides, dtype and device
    and which earlier argument it is the same tensor as (dynamo feeds one tensor passed twice once);
    each other value itself (a constant of the graph)."""
    first: dict[int, int] = {}
    return tuple(
        (_meta(t), first.setdefault(id(t), i)) if isinstance(t, torch.Tensor) else repr(t)
        for i, t in enumerate(pytree.tree_leaves(args))
    )


def _meta(t: torch.Tensor) -> tuple:
    return tuple(t.shape), tuple(t.stride()), str(t.dtype), str(t.device)


def _environment() -> dict:
    """What the compiled code depends on beyond its graph."""
    return {"format": FORMAT, "torch": torch.__version__, "options": OPTIONS,
            "threads": torch.get_num_threads(), "cpu": torch.backends.cpu.get_cpu_capability()}  # fmt: skip


def _hash(data: Any) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:32]


def _digest(fn: Callable, share: Hashable, signature: tuple) -> str:
    code = fn.__code__
    where = [code.co_filename, code.co_qualname, code.co_firstlineno]
    return _hash({**_environment(), "share": share, "signature": signature, "code": where,
                  "sources": _source_fingerprint(fn)})  # fmt: skip


def _source_fingerprint(fn: Callable) -> list[str]:
    """The sha256 of every source file the step's code may come from: this package's, ``fn``'s own,
    and those of the classes of the objects ``fn`` closes over and of their attributes (a user's model
    or rule outside the package), so that an edited step is never served its old graph."""
    files = set(Path(__file__).parent.rglob("*.py")) | {Path(fn.__code__.co_filename)}
    seen: set[int] = set()
    todo = [c.cell_contents for c in fn.__closure__ or ()]
    for _ in range(6):  # the objects reachable in six steps (rule -> controller -> critic -> ...)
        found: list[Any] = []
        for obj in todo:
            if id(obj) in seen or isinstance(obj, (torch.Tensor, type, types.ModuleType, str, bytes)):
                continue
            seen.add(id(obj))
            target = getattr(obj, "__func__", obj)
            code = getattr(target, "__code__", None)
            if code is not None:
                files.add(Path(code.co_filename))
            module = sys.modules.get(type(obj).__module__)
            if getattr(module, "__file__", None):
                files.add(Path(module.__file__))  # type: ignore[arg-type, union-attr]
            if isinstance(obj, dict):
                found += obj.values()
            elif isinstance(obj, (list, tuple, set, frozenset)):
                found += obj
            else:
                found += getattr(obj, "__dict__", {}).values()
                found += [getattr(obj, "__self__", None), getattr(target, "__closure__", None)]
                found += [c.cell_contents for c in getattr(target, "__closure__", None) or ()]
        todo = found
    site = Path(torch.__file__).parent.parent  # torch's own are covered by its version
    out = []
    for f in sorted(str(f) for f in files if f.is_file() and site not in Path(f).parents):
        if f not in _fingerprints:
            _fingerprints[f] = hashlib.sha256(Path(f).read_bytes()).hexdigest()
        out.append(f"{f}:{_fingerprints[f]}")
    return out


def _frame_locals(fn: Callable, args: tuple) -> dict[str, Any]:
    """What dynamo's sources name ``L[...]``: ``fn``'s free variables and its bound arguments."""
    free = dict(zip(fn.__code__.co_freevars, (c.cell_contents for c in fn.__closure__ or ()), strict=True))
    return {**free, **inspect.signature(fn).bind(*args).arguments}


def _resolve(f_locals: dict[str, Any], path: list) -> Any:
    value = f_locals[path[0][1]]
    for kind, key in path[1:]:
        value = getattr(value, key) if kind == "attr" else value[key]
    return value


def _path(source: Any) -> list:
    """A dynamo source (``L['step'].__self__.limits``) as plain data; raises on a kind it cannot be."""
    from torch._dynamo import source as S

    if isinstance(source, S.LocalSource):
        return [["local", source.local_name]]
    if isinstance(source, (S.UnspecializedNNModuleSource, S.NNModuleSource)):
        return _path(source.base)
    if isinstance(source, S.ClosureSource):  # a function the step calls: its cells
        return [*_path(source.base), ["attr", "__closure__"]]
    if isinstance(source, S.AttrSource):  # parameters', buffers' and cells' contents too
        return [*_path(source.base), ["attr", source.member]]
    if isinstance(source, (S.GetItemSource, S.DictGetItemSource)) and isinstance(source.index, (int, str)):
        return [*_path(source.base), ["item", source.index]]
    raise NotImplementedError(f"a compiled step's input comes from {source.name}, which it cannot save")


def _load(key_file: Path) -> _Plan | None:
    """The plan a share key's file names (its package, and how to feed it), or None if the file or
    the package is missing, unreadable, or not the package the file describes."""
    try:
        meta = json.loads(key_file.read_text())
        if meta["format"] != FORMAT:
            return None
        run = _load_package(saved_steps_dir() / f"{meta['package']}.pt2", meta["sha256"])
        if run is None:
            return None
        return _Plan(run, meta["sources"], meta["outputs"], pytree.treespec_loads(meta["out_spec"]))
    except Exception:  # missing, torn by a crash, from another torch: traced and compiled again
        return None


def _load_package(path: Path, sha256: str) -> Callable | None:
    try:
        if hashlib.sha256(path.read_bytes()).hexdigest() != sha256:
            return None
        # the loader itself, not ``aoti_load_package``: that one probes the CPU's vector ISAs in
        # subprocesses (seconds) for a warning only; the keys hold the CPU's capability instead
        loader = torch._C._aoti.AOTIModelPackageLoader(str(path), "model", False, 1, -1)  # type: ignore[attr-defined]
        return loader.boxed_run
    except Exception:
        return None


def _write(path: Path, payload: bytes) -> None:
    """``payload`` into ``path`` by an atomic rename (a reader sees the old file or the new one)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(payload)
    os.replace(tmp, path)


def _trace_and_compile(fn: Callable, args: tuple, digest: str | None) -> _Plan:
    """Trace ``fn`` on ``args`` and compile its graph (``_compile``); with a share key ``digest``,
    write the file that lets the next process skip the trace."""
    gm, inputs, sources, outputs, out_spec = _trace(fn, args)
    run, package, sha256 = _compile(gm, inputs)
    if digest is not None and package is not None:
        meta = {"format": FORMAT, "package": package, "sha256": sha256, "sources": sources,
                "outputs": outputs, "out_spec": pytree.treespec_dumps(out_spec)}  # fmt: skip
        with contextlib.suppress(OSError):  # a read-only cache: the next process traces again
            _write(saved_steps_dir() / f"{digest}.json", json.dumps(meta).encode())
    return _Plan(run, sources, outputs, out_spec)


def _trace(fn: Callable, args: tuple) -> tuple:
    """Dynamo's graph of ``fn(*args)``, its example inputs, where each input comes from (paths into
    ``fn``'s frame), which graph output each leaf of the result is, and the result's structure."""
    captured: dict[str, Any] = {}

    def backend(gm: torch.fx.GraphModule, example_inputs: list) -> Callable:
        captured["gm"], captured["inputs"] = gm, example_inputs
        captured["sources"] = [n.meta["grapharg"].source for n in gm.graph.nodes if n.op == "placeholder"]

        def run(*inputs):
            captured["outs"] = outs = gm(*inputs)
            return outs

        return run

    # a private copy, so that dynamo's cache of ``fn``'s code (and its recompile limit) is not touched
    result = torch.compile(private_copy(fn), backend=backend, fullgraph=True, dynamic=False)(*args)
    gm, inputs = captured["gm"], captured["inputs"]
    if not all(isinstance(t, torch.Tensor) for t in inputs):  # a Python number dynamo made an input
        raise NotImplementedError("a compiled step's graph takes tensors only")
    positions = {id(t): i for i, t in enumerate(captured["outs"])}
    leaves, out_spec = pytree.tree_flatten(result)
    if not all(isinstance(t, torch.Tensor) and id(t) in positions for t in leaves):
        raise NotImplementedError("a compiled step returns only tensors its graph computes")
    sources = [_path(s) for s in captured["sources"]]
    return gm, inputs, sources, [positions[id(t)] for t in leaves], out_spec


def _compile(gm: torch.fx.GraphModule, inputs: list) -> tuple[Callable, str | None, str | None]:
    """Dynamo's graph as a plain aten graph (``make_fx``: ``torch.func.grad`` and the loop bodies
    included), exported and compiled with AOTInductor into a package keyed by the graph itself
    (``_graph_digest``), or the package of that key an earlier process compiled; returns the loaded
    package's run, its key and its checksum."""
    from torch.fx.experimental.proxy_tensor import make_fx

    aten = _hoist_loop_constants(make_fx(gm, tracing_mode="real")(*inputs))
    graph = _graph_digest(aten, inputs)
    package = saved_steps_dir() / f"{graph}.pt2"
    sha_file = package.with_suffix(".sha256")
    with contextlib.suppress(OSError):
        sha256 = sha_file.read_text()
        run = _load_package(package, sha256)
        if run is not None:
            return run, graph, sha256
    with warnings.catch_warnings(), tempfile.TemporaryDirectory(prefix="slvsc_step_") as folder:
        # torch 2.13's export warns, through typing_extensions, of its own deprecated LeafSpec check
        warnings.filterwarnings("ignore", message=".*LeafSpec.* is deprecated", category=FutureWarning)
        program = torch.export.export(aten, tuple(inputs), strict=False).run_decompositions()
        built = Path(folder) / "step.pt2"
        torch._inductor.aoti_compile_and_package(
            program, package_path=str(built), inductor_configs=dict(OPTIONS)
        )
        data = built.read_bytes()
        sha256 = hashlib.sha256(data).hexdigest()
        try:  # the package first, then its checksum, which says it is whole
            _write(package, data)
            _write(sha_file, sha256.encode())
        except OSError:  # a read-only cache: run it from here, and the next process compiles again
            package = built
        run = _load_package(package, sha256)
    if run is None:
        raise RuntimeError(f"the compiled step {package} does not load")
    return run, graph, sha256


def _graph_digest(gm: torch.fx.GraphModule, inputs: list) -> str:
    """The key of an aten graph: its code (loop bodies included), the values of its constants, its
    inputs' signature and the environment."""
    constants = []
    for module in gm.modules():
        for node in module.graph.nodes:  # type: ignore[union-attr]
            value = getattr(module, node.target) if node.op == "get_attr" else None
            if isinstance(value, torch.Tensor):
                raw = value.detach().cpu().contiguous().view(-1).view(torch.uint8).numpy().tobytes()
                constants.append([node.target, _meta(value), hashlib.sha256(raw).hexdigest()])
    code = gm.print_readable(print_output=False, include_stride=True, include_device=True)
    return _hash({**_environment(), "code": code, "constants": constants,
                  "inputs": [_meta(t) for t in inputs]})  # fmt: skip


def _hoist_loop_constants(gm: torch.fx.GraphModule) -> torch.fx.GraphModule:
    """Tensor constants inside ``while_loop`` bodies and conditions (a ``torch.tensor`` of numbers
    that the body builds) become inputs of the loop, held by ``gm``: ``torch.export`` functionalizes
    a loop body and fails on a constant inside it (torch 2.13)."""
    for node in list(gm.graph.nodes):
        if not (node.op == "call_function" and node.target is torch.ops.higher_order.while_loop):
            continue
        cond_node, body_node, carried, additional = node.args
        subs = [getattr(gm, cond_node.target), getattr(gm, body_node.target)]
        for sub in subs:
            _hoist_loop_constants(sub)
        found: dict[int, torch.Tensor] = {}
        for sub in subs:
            for n in sub.graph.nodes:
                if n.op == "get_attr" and isinstance(getattr(sub, n.target), torch.Tensor):
                    found.setdefault(id(getattr(sub, n.target)), getattr(sub, n.target))
        if not found:
            continue
        for sub in subs:  # the loop's inputs are (*carried, *additional): new ones go last
            last = [n for n in sub.graph.nodes if n.op == "placeholder"][-1]
            held = {}
            for i, (key, value) in enumerate(found.items()):
                with sub.graph.inserting_after(last):
                    last = held[key] = sub.graph.placeholder(f"hoisted_{i}")
                last.meta["val"] = value
            for n in list(sub.graph.nodes):
                if n.op == "get_attr" and isinstance(getattr(sub, n.target), torch.Tensor):
                    n.replace_all_uses_with(held[id(getattr(sub, n.target))])
                    sub.graph.erase_node(n)
            sub.recompile()
        extra = []
        for i, value in enumerate(found.values()):
            name = f"_hoisted_{node.name}_{i}"
            gm.register_buffer(name, value, persistent=False)
            with gm.graph.inserting_before(node):
                extra.append(gm.graph.get_attr(name))
        node.args = (cond_node, body_node, carried, (*additional, *extra))
    gm.recompile()
    return gm
