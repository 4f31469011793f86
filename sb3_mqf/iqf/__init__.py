from sb3_mqf.iqf.iqf import IQF

__all__ = ["IQF"]
