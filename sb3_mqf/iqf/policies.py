"""IQF's policy: QF's Q-functional policy on ``n_agents`` agents."""

from sb3_mqf.qf.policies import MlpPolicy, MlpQFunctional, QFunctionalPolicy

__all__ = ["MlpPolicy", "MlpQFunctional", "QFunctionalPolicy"]
