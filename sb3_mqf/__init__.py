"""sb3-mqf: Q-functionals and Mixed Q-Functionals for Stable-Baselines3."""

from importlib.metadata import PackageNotFoundError, version

from sb3_mqf.cqf import CQF
from sb3_mqf.ddpg import CDDPG, IDDPG
from sb3_mqf.facmac import FACMAC
from sb3_mqf.iqf import IQF
from sb3_mqf.maddpg import MADDPG
from sb3_mqf.matd3 import MATD3
from sb3_mqf.mqf import MQF
from sb3_mqf.qf import QF

try:  # pyproject.toml's version, as installed
    __version__ = version("sb3-mqf")
except PackageNotFoundError:  # imported from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["CDDPG", "CQF", "FACMAC", "IDDPG", "IQF", "MADDPG", "MATD3", "MQF", "QF", "__version__"]
