"""MATD3 policy: MADDPG's actors and centralised critics with twin critics per agent.

:class:`~sb3_mqf.maddpg.policies.MADDPGPolicy` with ``n_critics=2`` by default (TD3's
clipped double Q-learning): the ``2 N`` critics are one batched network.
"""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.type_aliases import Schedule
from torch import nn

from sb3_mqf.maddpg.policies import MADDPGPolicy


class MATD3Policy(MADDPGPolicy):
    """Decentralised actors and ``n_critics`` centralised critics per agent (default: twin critics).

    Takes :class:`~sb3_mqf.maddpg.policies.MADDPGPolicy`'s arguments; ``n_critics``
    defaults to 2 (TD3's default).
    """

    def __init__(
        self,
        observation_space: spaces.Box,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: list[int] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        n_agents: int = 1,
        share_parameters: bool = False,
        agent_id: bool = False,
        n_critics: int = 2,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
    ):
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            net_arch,
            activation_fn,
            n_agents,
            share_parameters,
            agent_id,
            n_critics,
            optimizer_class,
            optimizer_kwargs,
        )


MlpPolicy = MATD3Policy
