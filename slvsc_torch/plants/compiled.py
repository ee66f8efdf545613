"""``torch.compile`` of a plant's sampled step, fused into one kernel per call (CPU inductor or CUDA).

The compiled function is pure, ``(x, a) -> x_next``, and closes over the plant's constants (masses,
``tau``, integrator); build a new one after changing the plant. Compilation happens lazily on the first
call (seconds on CPU; inductor needs a C++ compiler) and again for each new dtype, device or thread
count, and for each new batch shape when ``dynamic=False``.

On CPU the state ``(..., 4)`` is read column by column (stride 4), and inductor's tiling heuristic
then refuses to vectorize the loop (scalar ``std::sin``); ``vectorize_strided=True`` turns that
heuristic off (``cpp.enable_tiling_heuristics=False``), which lets inductor emit gathered SIMD loads and
makes large batches about twice as fast (``scripts/bench/bench_plant.py``). It has no effect on CUDA.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch

from slvsc_torch.plants.base import EulerLagrangePlant


def compiled_step(
    plant: EulerLagrangePlant,
    *,
    dynamic: bool | None = False,
    fullgraph: bool = True,
    vectorize_strided: bool = True,
    **compile_kwargs: Any,
) -> Callable[[torch.Tensor, torch.Tensor], torch.Tensor]:
    """Return ``torch.compile``'d ``plant.step`` as a pure function ``(x, a) -> x_next``.

    ``dynamic=False`` (default) specializes on the batch shape, which gives the fastest kernels for a
    fixed batch; pass ``dynamic=None`` or ``True`` to avoid recompiling for every batch size. Extra
    keyword arguments (``mode=...``, ``backend=...``, ``options=...``) go to ``torch.compile``;
    ``vectorize_strided`` is ignored when ``mode`` is given (torch.compile takes ``mode`` or
    ``options``, not both).
    """

    def step(x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        return plant.step(x, a)

    if vectorize_strided and "mode" not in compile_kwargs:
        options = dict(compile_kwargs.pop("options", None) or {})
        options.setdefault("cpp.enable_tiling_heuristics", False)
        compile_kwargs["options"] = options
    return torch.compile(step, dynamic=dynamic, fullgraph=fullgraph, **compile_kwargs)


class _StepModule(torch.nn.Module):
    def __init__(self, plant: EulerLagrangePlant) -> None:
        super().__init__()
        self.plant = plant

    def forward(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        return self.plant.step(x, a)


def aot_compiled_step(
    plant: EulerLagrangePlant,
    *,
    dtype: torch.dtype = torch.float32,
    device: str | torch.device = "cpu",
    vectorize_strided: bool = True,
) -> Callable[[torch.Tensor, torch.Tensor], torch.Tensor]:
    """``plant.step`` ahead-of-time compiled with ``torch.export`` and AOTInductor: ``(x, a) -> x_next``.

    Lower per-call overhead than ``compiled_step`` (no Dynamo guards or AOTAutograd wrappers at call
    time), which matters at small and medium batches on CPU; the price is a longer compile (tens of
    seconds on CPU) and a narrower function: inference only (no autograd), fixed ``dtype`` and
    ``device``, inputs of shape ``(..., 2 n)`` and ``(..., m)`` (flattened to one dynamic batch axis),
    and the intra-op thread count of the moment of compilation baked into the kernel.
    """
    import tempfile

    n, m = 2 * plant.n_coords, plant.n_inputs
    example = (torch.zeros(8, n, dtype=dtype, device=device), torch.zeros(8, m, dtype=dtype, device=device))
    batch = torch.export.Dim("batch", min=1)
    with torch.no_grad():
        program = torch.export.export(_StepModule(plant), example, dynamic_shapes=({0: batch}, {0: batch}))
    configs = {"cpp.enable_tiling_heuristics": False} if vectorize_strided else {}
    with tempfile.TemporaryDirectory(prefix="slvsc_aoti_") as folder:
        path = torch._inductor.aoti_compile_and_package(
            program, package_path=f"{folder}/step.pt2", inductor_configs=configs
        )
        runner = torch._inductor.aoti_load_package(path)

    def step(x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        if x.dim() == 2:
            return runner(x, a.to(x.dtype))
        lead = x.shape[:-1]
        return runner(x.reshape(-1, n), a.to(x.dtype).reshape(-1, m)).reshape(*lead, n)

    return step
