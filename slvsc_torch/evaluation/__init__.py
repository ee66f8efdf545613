"""The evaluation protocol and success-rate statistics."""

from slvsc_torch.evaluation.metrics import wilson_interval
from slvsc_torch.evaluation.protocol import EvalResult, evaluate

__all__ = ["EvalResult", "evaluate", "wilson_interval"]
