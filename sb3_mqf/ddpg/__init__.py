from sb3_mqf.ddpg.ddpg import CDDPG, IDDPG
from sb3_mqf.ddpg.policies import DDPGPolicy, MlpPolicy, PerAgentDDPGPolicy

__all__ = ["CDDPG", "IDDPG", "DDPGPolicy", "MlpPolicy", "PerAgentDDPGPolicy"]
