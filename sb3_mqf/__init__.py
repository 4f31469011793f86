"""sb3-mqf: Q-functionals and Mixed Q-Functionals for Stable-Baselines3."""

from sb3_mqf.qf import QF

__version__ = "0.1.0"

__all__ = ["QF", "__version__"]
