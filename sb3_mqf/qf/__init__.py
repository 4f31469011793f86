from sb3_mqf.qf.policies import MlpQFunctional
from sb3_mqf.qf.qf import QF

__all__ = ["QF", "MlpQFunctional"]
