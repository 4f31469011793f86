"""Policies of QF: the Q-functional policy under SB3-style aliases."""

from sb3_mqf.common.policies import QFunctionalPolicy

MlpQFunctional = QFunctionalPolicy

__all__ = ["MlpQFunctional", "QFunctionalPolicy"]
