"""The online learning rule (Eq. 13-18) and the batched trainer."""

from slvsc_torch.learning.adhdp import ADHDP, ADHDPSettings
from slvsc_torch.learning.trainer import Trainer

__all__ = ["ADHDP", "ADHDPSettings", "Trainer"]
