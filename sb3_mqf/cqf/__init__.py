from sb3_mqf.cqf.cqf import CQF
from sb3_mqf.cqf.policies import MlpPolicy, MlpQFunctional, QFunctionalPolicy

__all__ = ["CQF", "MlpPolicy", "MlpQFunctional", "QFunctionalPolicy"]
