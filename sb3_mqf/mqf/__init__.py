from sb3_mqf.mqf.mqf import MQF
from sb3_mqf.mqf.policies import MixedQFunctionalPolicy, MlpMixedQFunctional

__all__ = ["MQF", "MixedQFunctionalPolicy", "MlpMixedQFunctional"]
