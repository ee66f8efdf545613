"""TensorBoard logging with namespaced tags, the Figure 2 image, and hyperparameters in the same run."""

from __future__ import annotations

from pathlib import Path

import torch
from torch.utils.tensorboard import SummaryWriter
from torch.utils.tensorboard.summary import hparams


class TensorBoardLogger:
    """Scalars over learning steps: mean over learners and learner 0, under ``state/``, ``surface/``,
    ``cost/``, ``critic/``, ``losses/`` and ``charts/``."""

    def __init__(self, log_dir: str | Path) -> None:
        self.writer = SummaryWriter(log_dir=str(log_dir))

    def log_step(
        self, step: int, stats: dict[str, torch.Tensor], failures: torch.Tensor, state_names: tuple[str, ...]
    ) -> None:
        """One step's scalars; ``state_names`` (the plant's spec) name the ``state/`` tags."""
        scalars: dict[str, torch.Tensor] = {}
        x = stats["x"]
        for i, name in enumerate(state_names):
            scalars[f"state/{name}_mean"] = x[:, i].mean()
            scalars[f"state/{name}_learner0"] = x[0, i]
        for i in range(stats["s"].shape[-1]):
            scalars[f"surface/s{i + 1}_mean"] = stats["s"][:, i].mean()
            scalars[f"surface/s{i + 1}_learner0"] = stats["s"][0, i]
        for i in range(stats["u"].shape[-1]):
            scalars[f"action/u{i + 1}_mean"] = stats["u"][:, i].mean()
        for key, tag in (("U", "cost/U"), ("J", "critic/J"), ("e_c", "losses/e_c"), ("e_a", "losses/e_a")):
            scalars[f"{tag}_mean"] = stats[key].mean()
            scalars[f"{tag}_learner0"] = stats[key][0]
        scalars["charts/failures_mean"] = failures.float().mean()
        scalars["charts/failures_learner0"] = failures[0]
        values = torch.stack([v.double() for v in scalars.values()]).tolist()  # one device sync
        for tag, value in zip(scalars, values, strict=True):
            self.writer.add_scalar(tag, value, step)

    def log_figure(self, tag: str, figure, step: int) -> None:
        self.writer.add_figure(tag, figure, step)

    def log_hparams(self, hparam_dict: dict, metric_dict: dict) -> None:
        """Hyperparameters and final metrics in this run's folder (not a separate sub-run)."""
        clean = {k: v if isinstance(v, (int, float, str, bool)) else str(v) for k, v in hparam_dict.items()}
        exp, ssi, sei = hparams(clean, metric_dict)
        fw = self.writer._get_file_writer()
        for summary in (exp, ssi, sei):
            fw.add_summary(summary)
        for k, v in metric_dict.items():
            self.writer.add_scalar(k, v)

    def close(self) -> None:
        self.writer.flush()
        self.writer.close()
