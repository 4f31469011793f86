"""CQF's policy: QF's Q-functional policy on the joint observation and action."""

from sb3_mqf.qf.policies import MlpPolicy, MlpQFunctional, QFunctionalPolicy

__all__ = ["MlpPolicy", "MlpQFunctional", "QFunctionalPolicy"]
