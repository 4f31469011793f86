from sb3_mqf.facmac.facmac import FACMAC
from sb3_mqf.facmac.policies import FACMACPolicy, MlpPolicy

__all__ = ["FACMAC", "FACMACPolicy", "MlpPolicy"]
