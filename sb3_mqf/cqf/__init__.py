from sb3_mqf.cqf.cqf import CQF

__all__ = ["CQF"]
