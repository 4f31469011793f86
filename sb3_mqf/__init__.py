"""sb3-mqf: Q-functionals and Mixed Q-Functionals for Stable-Baselines3."""

from sb3_mqf.cqf import CQF
from sb3_mqf.ddpg import CDDPG, IDDPG
from sb3_mqf.facmac import FACMAC
from sb3_mqf.iqf import IQF
from sb3_mqf.maddpg import MADDPG
from sb3_mqf.matd3 import MATD3
from sb3_mqf.mqf import MQF
from sb3_mqf.qf import QF

__version__ = "0.1.0"

__all__ = ["CDDPG", "CQF", "FACMAC", "IDDPG", "IQF", "MADDPG", "MATD3", "MQF", "QF", "__version__"]
