"""MQF: Mixed Q-Functionals (Findik & Ahmadzadeh), eq. (9)-(10) of the paper.

Per-agent Q-functionals are trained together on the team reward through a
monotonic mixer, and act on their own (centralised training, decentralised
execution). The update, for a joint transition ``(s, a, r, s')`` of one copy::

    Q_tot  = mixer_s(Q_1(s_1, a_1), ..., Q_N(s_N, a_N))
    y      = team_reward + gamma * (1 - terminal) * mixer_target_s'(max_{a'} Q_1_target(s'_1, a'), ...)
    loss   = L(Q_tot, y)

Taking each agent's own max inside the target mixer is the max of ``Q_tot``
because VDN and QMIX are monotonic in each ``Q_i``. All agents' maxima use one
shared sampled action set.
"""

from __future__ import annotations

from typing import Any, ClassVar

import torch as th
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.utils import polyak_update

from sb3_mqf.common.mixers import MIXERS
from sb3_mqf.iqf.iqf import IQF
from sb3_mqf.mqf.policies import MixedQFunctionalPolicy, MlpMixedQFunctional
from sb3_mqf.qf.qf import AgentBatch


class MQF(IQF):
    """Mixed Q-functionals on the agents layout.

    Takes IQF's arguments (see :class:`~sb3_mqf.iqf.iqf.IQF`, including how
    timesteps are counted on the agents layout) plus:

    :param mixer: ``"vdn"`` (sum) or ``"qmix"`` (state-conditioned monotonic mixing network)
    :param mixer_kwargs: mixer options, e.g. ``dict(embed_dim=32, hypernet_embed=64)`` for QMIX

    The team reward is ``team_reward_weight * sum_i r_i`` (the env's
    ``team_reward_weight``, 1 unless the env says otherwise); the global state the
    mixer sees is the concatenation of all agents' observations.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpQFunctional": MlpMixedQFunctional,
        "MlpMixedQFunctional": MlpMixedQFunctional,
    }
    policy: MixedQFunctionalPolicy

    def __init__(
        self,
        policy: Any,
        env: Any,
        mixer: str = "vdn",
        mixer_kwargs: dict[str, Any] | None = None,
        **kwargs: Any,
    ):
        if mixer not in MIXERS:
            raise ValueError(f"Unknown mixer {mixer!r}: valid mixers are {', '.join(MIXERS)}")
        policy_kwargs = dict(kwargs.pop("policy_kwargs", None) or {})
        policy_kwargs.update(mixer=mixer, mixer_kwargs=dict(mixer_kwargs or {}))
        super().__init__(policy, env, policy_kwargs=policy_kwargs, **kwargs)

    def _predictions_and_targets(self, batch: AgentBatch) -> tuple[th.Tensor, th.Tensor]:
        """``Q_tot`` ``[B, n_critics, 1]`` and the team target ``y`` ``[B, 1, 1]``."""
        size = batch.observations.shape[0]
        states = batch.observations.reshape(size, -1)
        next_states = batch.next_observations.reshape(size, -1)
        team_rewards = self.team_reward_weight * batch.rewards.sum(dim=1, keepdim=True)  # [B, 1]
        with th.no_grad():
            next_values = self.policy.next_values(batch.next_observations, self.double_q)  # [B, N]
            next_total = self.policy.mix(next_values, next_states, target=True)  # [B, 1]
            targets = team_rewards + (1.0 - batch.dones) * batch.discounts * next_total
        q_total = self.policy.mix(
            self.policy.q_values(batch.observations, batch.actions), states
        )  # [B, C, 1]
        return q_total, targets.unsqueeze(1)

    def _update_targets(self) -> None:
        super()._update_targets()
        polyak_update(self.policy.mixer.parameters(), self.policy.mixer_target.parameters(), self.tau)
