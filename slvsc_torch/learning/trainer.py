"""Many independent learners, each with its own plant, learning online (Section 4.2 and 5.2).

The trainer owns the learning state and advances it with its rule's ``step`` (a ``LearningRule``),
eagerly or compiled. It knows nothing about Hydra, TensorBoard or files; the scripts wire those to it.
"""

from __future__ import annotations

import time
from collections.abc import Hashable
from typing import cast

import torch
from torch.utils._pytree import tree_flatten, tree_map, tree_unflatten

from slvsc_torch.compiling import compile_step, loop
from slvsc_torch.learning.rule import SHARED, LearningRule, State

CHUNK = 50  # the most sampling steps one call of the compiled step advances
# on the CPU, the most learners one call steps; more run in blocks of this many, one after the other
# (docs/speed.md measures the blocks)
BLOCK = 1024


def split(state: State, size: int) -> list[State]:
    """``state``'s learners in blocks of ``size`` (views; the last block may be smaller), each block a
    state of its own: the ``SHARED`` entries are every block's, the others sliced on their first axis."""
    n = state["ids"].shape[0]
    if n <= size:
        return [state]
    return [
        cast(
            State,
            {k: v if k in SHARED else tree_map(lambda t, a=a: t[a : a + size], v) for k, v in state.items()},
        )
        for a in range(0, n, size)
    ]


def join(blocks: list, shared: frozenset = SHARED) -> dict:
    """The inverse of ``split``: the blocks' learners in order, and the first block's ``shared``
    entries (none for the step's records, which are all per learner)."""
    if len(blocks) == 1:
        return blocks[0]
    return {
        k: v if k in shared else tree_map(lambda *ts: torch.cat(ts), *(b[k] for b in blocks))
        for k, v in blocks[0].items()
    }


class Trainer:
    """``N`` learners stepping their own plants and learning at every sampling step.

    ``learn_steps(k)`` advances every learner ``k <= CHUNK`` steps in one call. ``compile=True``
    compiles that call whole (``compiling.compile_step``, one graph, fixed shapes): the step is the body
    of a ``while_loop`` that inductor runs as a loop in C++, so one graph serves every ``k`` and the
    Python overhead is paid once per call instead of once per step. One graph per (learn or not) and
    shape, compiled on the first call (its time is ``compile_s``); the saved package makes later runs
    of the same key load it in a fraction of a second. The compiled step gives the eager
    step's numbers to round-off (tests/test_engine.py); over many float32 steps a rounding
    difference can flip a bang-bang decision, so a compiled run and an eager run of the same seed
    agree in their statistics, not bit for bit (each is bit-for-bit reproducible, and so is a run
    resumed with the same ``compile``, whatever the calls' ``k``). More than ``block`` learners
    step in blocks of ``block``, one call each: a block's tensors stay in the core's cache
    through the call's steps, where all of 65,536 learners' would not, and every learner count that
    is a multiple of ``block`` runs one compiled graph. The learners never interact (the rule's contract,
    ``learning/rule.py``), so blocks change no bit (tests/test_engine.py).
    """

    def __init__(
        self,
        rule: LearningRule,
        compile: bool = False,
        share: Hashable | None = None,
        block: int | None = None,
    ) -> None:
        self.rule = rule
        # learners per call, so that a block's tensors stay in the core's cache; None: BLOCK on the
        # CPU, all at once on an accelerator (whose kernels want every learner)
        cpu = torch.device(rule.device).type == "cpu"
        self.block = int(block) if block is not None else BLOCK if cpu else rule.controller.n_learners
        self.controller = rule.controller
        self.compiled = bool(compile)
        self.share = share  # trainers of one key share one compiled step (compiling.compile_step)
        self.state = rule.init_state()
        self.compile_s = 0.0
        self._fns: dict[bool, object] = {}
        rule.eager = not self.compiled

    # --- views of the state -----------------------------------------------------------------------
    @property
    def x(self) -> torch.Tensor:
        return self.state["x"]

    @property
    def step_count(self) -> int:
        return int(self.state["step"])

    @property
    def failures(self) -> torch.Tensor:
        return self.state["failures"]

    @property
    def diverged(self) -> torch.Tensor:
        return self.state["diverged"]

    # --- stepping ---------------------------------------------------------------------------------
    def _fn(self, learn: bool):
        fn = self._fns.get(learn)
        if fn is None:
            one = self._compiled(learn) if self.compiled else self._eager(learn)

            def fn(state, k):  # one call per block of learners (compiled: one graph per block size)
                out = [one(block, k) for block in split(state, self.block)]
                record = None if out[0][2] is None else join([o[2] for o in out], shared=frozenset())
                return join([o[0] for o in out]), out[0][1], record  # learner 0 is the first block's

            if self.compiled:
                t0 = time.perf_counter()
                fn(self.state, 0)  # compile now, result discarded: the step is pure
                self.compile_s += time.perf_counter() - t0
            self._fns[learn] = fn
        return fn

    def _eager(self, learn: bool):
        step = self.rule.step

        def body(i, state, rows, rec):
            state, rec = step(state, learn)
            return i + 1, state, [*rows, state["x"][0]], rec

        def run(state, k):
            _, state, rows, rec = loop(lambda i, *_: i < k, body, (0, state, [], None), compiled=False)
            return state, torch.stack(rows) if rows else state["x"][:0], rec

        return run

    def _compiled(self, learn: bool):
        """``(block, k) -> (block, trajectory, record)`` compiled, the step inside a ``while_loop``."""
        step = self.rule.step
        first = split(self.state, self.block)[0]  # the graph steps one block of learners
        leaves, spec = tree_flatten(first)
        # the record's structure, from one eager step without learning (result discarded): its record
        # is a learning step's, and it takes no gradient, so a warm run that loads its saved step never
        # imports dynamo (torch.func.grad does, about 1 s); the trace checks that the two agree
        _, probe = step(first, False)
        rec_leaves, rec_spec = tree_flatten(probe)
        rec_like = [(r.shape[1:], r.dtype) for r in rec_leaves]  # per learner
        n_state = len(leaves)

        def chunk(k, *leaves):
            state = tree_unflatten(list(leaves), spec)
            x = state["x"]
            traj = torch.zeros(CHUNK, x.shape[-1], dtype=x.dtype, device=x.device)
            rec = [torch.zeros(len(x), *shape, dtype=dtype, device=x.device) for shape, dtype in rec_like]
            rows = torch.arange(CHUNK, device=x.device)

            def body(i, traj, *carry):
                new, out = step(tree_unflatten(list(carry[:n_state]), spec), learn)
                last = i == k - 1  # the record is the call's last step's
                out, out_spec = tree_flatten(out)
                if out_spec != rec_spec:
                    raise ValueError(f"{type(self.rule).__name__}.step's record differs with learn={learn}")
                out = [torch.where(last, r, old) for r, old in zip(out, carry[n_state:], strict=True)]
                traj = torch.where((rows == i).unsqueeze(-1), new["x"][0], traj)
                given = {id(t) for t in carry}  # a loop's output may not alias its input
                new = [t.clone() if id(t) in given else t for t in tree_flatten(new)[0]]
                return (i + 1, traj, *new, *out)

            start = torch.zeros((), dtype=torch.long, device=x.device)
            out = loop(lambda i, *_: i < k, body, (start, traj, *leaves, *rec), compiled=True)
            return out[1], out[2 : 2 + n_state], out[2 + n_state :]

        fn = compile_step(chunk, None if self.share is None else (self.share, learn))
        device = self.rule.device

        def run(state, k):
            traj, new, rec = fn(torch.tensor(k, device=device), *tree_flatten(state)[0])
            return tree_unflatten(list(new), spec), traj[:k], tree_unflatten(list(rec), rec_spec)

        return run

    def warm_up(self, learn: bool = True) -> None:
        """Compile the step now (a no-op when eager), so that timing starts after it."""
        self._fn(learn)

    def learn_steps(self, k: int, learn: bool = True) -> tuple[torch.Tensor, dict[str, torch.Tensor] | None]:
        """``k`` sampling steps for every learner (``0 <= k <= CHUNK``): learner 0's state after each
        step, shape ``(k, 2n)``, and the last step's record (the rule's ``step``'s; None when ``k = 0``)."""
        if not 0 <= k <= CHUNK:
            raise ValueError(f"k={k!r} is not allowed; one call advances 0 to {CHUNK} steps")
        self.state, traj, rec = self._fn(learn)(self.state, k)
        return traj, (rec if k > 0 else None)

    def learn_step(self, record: bool = False, learn: bool = True) -> dict[str, torch.Tensor] | None:
        """One sampling step for every learner; returns the step's record when ``record``."""
        rec = self.learn_steps(1, learn)[1]
        return rec if record else None

    def write_back(self):
        """Copy the learned weights into ``controller`` (for freezing, evaluation and checkpoints)."""
        with torch.no_grad():
            for kind, module in (("critic", self.controller.critic), ("actor", self.controller.actor)):
                for name, p in ({} if module is None else dict(module.named_parameters())).items():
                    p.copy_(self.state["params"][kind][name])
        return self.controller

    def state_dict(self) -> dict:
        return {k: v for k, v in self.state.items()}

    def load_state_dict(self, state: dict) -> None:
        """Continue from a ``state_dict``; the keys and shapes must be those of this trainer's state."""
        device = self.rule.device

        def move(ref, new, key):
            if isinstance(ref, dict):
                if set(ref) != set(new):
                    raise KeyError(f"{key}: expected entries {sorted(ref)}, found {sorted(new)}")
                return {k: move(ref[k], new[k], f"{key}.{k}") for k in ref}
            if tuple(ref.shape) != tuple(new.shape):
                raise RuntimeError(f"{key}: shape {tuple(new.shape)} where {tuple(ref.shape)} is expected")
            return new.to(device=device, dtype=ref.dtype)

        if "plant" not in state and "plant" in self.state:  # saved before the plant's parameters
            state = {**state, "plant": self.state["plant"]}  # joined the state: the config's plant
        if "ids" not in state:  # saved before the learners' numbers joined the state: 0 to N - 1
            state = {**state, "ids": self.state["ids"]}
        self.state = move(self.state, state, "state")
        self.write_back()
