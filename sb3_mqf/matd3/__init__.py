from sb3_mqf.matd3.matd3 import MATD3
from sb3_mqf.matd3.policies import MATD3Policy, MlpPolicy

__all__ = ["MATD3", "MATD3Policy", "MlpPolicy"]
