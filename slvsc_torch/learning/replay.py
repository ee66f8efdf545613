"""Replay of earlier transitions (``critic.replay > 0``): a ring buffer per learner, and the batch of
one inner cycle (the current transition plus some drawn from the buffer).

Si and Wang (2001) iterate many cycles per sampling step on the same online data; replay widens that
data with transitions already seen. Pure functions of tensors, so the compiled step takes them whole;
``ADHDP`` calls them (``learning/adhdp.py``). The paper is silent on replay: it is an option, off by
default (docs/results.md measures it: it lost on the frozen protocol).
"""

from __future__ import annotations

import torch

from slvsc_torch import rng

FIELDS = ("x", "u", "x_next", "U_next", "failed")  # one transition


def empty_buffer(
    n: int, capacity: int, state_dim: int, n_inputs: int, dtype: torch.dtype, device: torch.device
) -> dict[str, torch.Tensor]:
    """``capacity`` zeroed transitions per learner, shapes ``(N, capacity, ...)``."""

    def z(*shape, dtype=dtype):
        return torch.zeros(n, capacity, *shape, dtype=dtype, device=device)

    return {"x": z(state_dim), "u": z(n_inputs), "x_next": z(state_dim), "U_next": z(),
            "failed": z(dtype=torch.bool)}  # fmt: skip


def remember(buffer: dict, writes: torch.Tensor, transition: dict) -> dict:
    """The ring buffer with each learner's current transition written at slot ``writes % capacity``."""
    cap = buffer["x"].shape[1]
    hit = torch.arange(cap, device=writes.device) == writes % cap
    return {
        k: torch.where(hit.view(1, cap, *([1] * (v.dim() - 1))), v.unsqueeze(1), buffer[k])
        for k, v in transition.items()
    }


def batch(
    transition: dict,
    buffer: dict | None,
    writes: torch.Tensor | None,
    size: int,
    seed: torch.Tensor,
    learner_ids: torch.Tensor,
    cycle: int | torch.Tensor,
) -> tuple[torch.Tensor, ...]:
    """The current transition plus ``size - 1`` drawn uniformly from the ``min(writes, capacity)``
    filled slots, shapes ``(N, size, ...)`` in ``FIELDS`` order; the draw is a hash of (seed,
    learner, writes, cycle), so a resumed run replays what the uninterrupted one would have.
    Without a buffer (or ``size == 1``), the current transition alone, ``(N, 1, ...)``."""
    cur = tuple(transition[k].unsqueeze(1) for k in FIELDS)
    if buffer is None or writes is None or size == 1:
        return cur
    x = transition["x"]
    n, b, cap = x.shape[0], size - 1, buffer["x"].shape[1]
    filled = torch.clamp(writes, max=cap)
    counter = (writes * 1024 + cycle) * 64 + torch.arange(b, device=x.device).view(1, b)
    draw = rng.uniform(seed, learner_ids.view(n, 1), counter, rng.STREAM_REPLAY, torch.float64)
    idx = torch.minimum((draw * filled).long(), filled - 1)
    take = []
    for k in FIELDS:
        v = buffer[k]
        take.append(torch.gather(v, 1, idx.view(n, b, *([1] * (v.dim() - 2))).expand(n, b, *v.shape[2:])))
    return tuple(torch.cat((c, t), dim=1) for c, t in zip(cur, take, strict=True))
