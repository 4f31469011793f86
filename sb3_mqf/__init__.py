"""sb3-mqf: Q-functionals and Mixed Q-Functionals for Stable-Baselines3."""

from sb3_mqf.cqf import CQF
from sb3_mqf.iqf import IQF
from sb3_mqf.mqf import MQF
from sb3_mqf.qf import QF

__version__ = "0.1.0"

__all__ = ["CQF", "IQF", "MQF", "QF", "__version__"]
