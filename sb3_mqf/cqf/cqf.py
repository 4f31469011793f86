"""CQF: one centralised Q-functional over the joint action of all agents.

QF on the central layout: the observation is the concatenation of the agents'
observations, the action their joint action, the reward the team reward. The
basis grows as ``C(rank + N d, N d)`` with ``N`` agents of ``d`` action
dimensions, which is the scaling problem MQF avoids.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

from sb3_mqf.common.multi_agent import resolve_env
from sb3_mqf.qf.qf import QF

#: Joint bases with more terms than this trigger a warning.
LARGE_BASIS_TERMS = 256


class CQF(QF):
    """Centralised Q-functionals on the central layout.

    Takes QF's arguments (see :class:`~sb3_mqf.qf.qf.QF`); ``env`` is a
    central-layout VecEnv (``make_vec_env(id, layout="central")``) or a scenario id.
    Warns when the joint basis has more than ``LARGE_BASIS_TERMS`` terms.
    """

    layout = "central"

    def __init__(self, policy: Any, env: Any, seed: int | None = None, **kwargs: Any):
        env = resolve_env(env, self.layout, type(self).__name__, seed)
        super().__init__(policy, env, seed=seed, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        basis = self.policy.basis
        if basis.n_terms > LARGE_BASIS_TERMS:
            warnings.warn(
                f"CQF's joint basis has {basis.n_terms} terms ({basis.basis}, rank {basis.rank}, joint action "
                f"dimension {basis.action_dim}: C({basis.rank} + {basis.action_dim}, {basis.action_dim}) = "
                f"{math.comb(basis.rank + basis.action_dim, basis.action_dim)}"
                f"{' x 2' if basis.basis == 'fourier' else ''}); it grows combinatorially with the number "
                "of agents, consider MQF",
                stacklevel=2,
            )
