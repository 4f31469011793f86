from sb3_mqf.iqf.iqf import IQF
from sb3_mqf.iqf.policies import MlpPolicy, MlpQFunctional, QFunctionalPolicy

__all__ = ["IQF", "MlpPolicy", "MlpQFunctional", "QFunctionalPolicy"]
