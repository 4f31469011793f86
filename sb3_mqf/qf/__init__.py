from sb3_mqf.qf.policies import MlpPolicy, MlpQFunctional, QFunctionalPolicy
from sb3_mqf.qf.qf import QF

__all__ = ["QF", "MlpPolicy", "MlpQFunctional", "QFunctionalPolicy"]
