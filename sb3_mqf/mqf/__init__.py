from sb3_mqf.mqf.mqf import MQF
from sb3_mqf.mqf.policies import MixedQFunctionalPolicy, MlpMixedQFunctional, MlpPolicy, MlpQFunctional

__all__ = ["MQF", "MixedQFunctionalPolicy", "MlpMixedQFunctional", "MlpPolicy", "MlpQFunctional"]
