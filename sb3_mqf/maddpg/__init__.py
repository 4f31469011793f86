from sb3_mqf.maddpg.maddpg import MADDPG
from sb3_mqf.maddpg.policies import MADDPGPolicy, MlpPolicy

__all__ = ["MADDPG", "MADDPGPolicy", "MlpPolicy"]
