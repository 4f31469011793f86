"""The Q-functional policy of QF, IQF and CQF (MQF's adds a mixer): ``Q_i(s, a) = c_i(s) . phi(a)``.

It works on tensors shaped ``[batch, n_agents, ...]`` (``n_agents = 1`` for
single-agent QF and for the centralised CQF), so that one code path serves all
algorithms: the coefficient networks of all agents and of all twin critics are
evaluated in one batched call, and the values of all sampled actions for all
agents and states are one matrix product.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn

from sb3_mqf.common.action_sampling import ActionSampler
from sb3_mqf.common.basis import ActionBasis
from sb3_mqf.common.torch_layers import BatchedMlp
from sb3_mqf.common.utils import agent_rows, one_hot_ids

DEFAULT_NET_ARCH = (256, 256, 256)


class QFunctionalPolicy(BasePolicy):
    """Q-functional policy: coefficient networks, an action basis and greedy action selection.

    ``Q_i(s, a) = c_i(s) . phi(a)``. Acting and targets take the max over one shared
    set of sampled actions (see :class:`~sb3_mqf.common.action_sampling.ActionSampler`).
    Actions are rescaled to ``[-1, 1]`` for the basis, so any bounded Box works
    (``squash_output=True``: SB3 unscales the returned actions).

    :param observation_space: observation space of one agent
    :param action_space: action space of one agent
    :param lr_schedule: learning rate schedule
    :param net_arch: hidden layers of each coefficient network (default 3 x 256)
    :param activation_fn: activation of the coefficient networks (default tanh)
    :param basis: ``"polynomial"``, ``"legendre"`` or ``"fourier"``
    :param rank: maximal total degree of the basis
    :param scale_by_norm: divide basis term ``k`` by ``||k||^2``
    :param n_action_samples: sampled actions per greedy evaluation (acting and targets)
    :param action_bank_size: draw a bank of this many actions once and index it at random
    :param n_critics: number of coefficient networks per agent; with 2, the min over
        them is used for acting and targets (TD3-style twin estimates)
    :param n_agents: agents whose observations arrive together (1 for QF and CQF)
    :param share_parameters: one coefficient network for all agents, or one each
    :param agent_id: append a one-hot agent id to each agent's observation (useful with
        shared parameters, so agents can still behave differently)
    :param optimizer_class: optimizer class
    :param optimizer_kwargs: optimizer keyword arguments (besides the learning rate)
    """

    def __init__(
        self,
        observation_space: spaces.Box,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: list[int] | None = None,
        activation_fn: type[nn.Module] = nn.Tanh,
        basis: str = "polynomial",
        rank: int = 2,
        scale_by_norm: bool = False,
        n_action_samples: int = 1000,
        action_bank_size: int | None = None,
        n_critics: int = 1,
        n_agents: int = 1,
        share_parameters: bool = True,
        agent_id: bool = False,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
    ):
        super().__init__(
            observation_space,
            action_space,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            squash_output=True,
        )
        if not isinstance(n_critics, int) or n_critics < 1:
            raise ValueError(f"n_critics must be an integer >= 1, got {n_critics!r}")
        if not isinstance(n_agents, int) or n_agents < 1:
            raise ValueError(f"n_agents must be an integer >= 1, got {n_agents!r}")
        self.net_arch = list(DEFAULT_NET_ARCH if net_arch is None else net_arch)
        self.activation_fn = activation_fn
        self.n_critics = n_critics
        self.n_agents = n_agents
        self.share_parameters = share_parameters
        self.agent_id = agent_id
        self.obs_dim = int(np.prod(observation_space.shape))
        self.action_dim = int(np.prod(action_space.shape))
        self.basis = ActionBasis(self.action_dim, rank, basis, scale_by_norm)
        self.sampler = ActionSampler(self.basis, n_action_samples, action_bank_size)
        self._build(lr_schedule)

    def _make_coefficient_net(self) -> BatchedMlp:
        in_dim = self.obs_dim + (self.n_agents if self.agent_id else 0)
        members = self.n_critics * (1 if self.share_parameters else self.n_agents)
        return BatchedMlp(in_dim, self.basis.n_terms, self.net_arch, self.activation_fn, members)

    def _build(self, lr_schedule: Schedule) -> None:
        self.q_net = self._make_coefficient_net()
        self.q_net_target = self._make_coefficient_net()
        self.q_net_target.load_state_dict(self.q_net.state_dict())
        self.q_net_target.requires_grad_(False)
        self.optimizer = self.optimizer_class(
            self.trained_parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )

    def trained_parameters(self) -> list[nn.Parameter]:
        """Parameters the optimizer updates (MQF's policy adds its mixer)."""
        return list(self.q_net.parameters())

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            net_arch=self.net_arch,
            activation_fn=self.activation_fn,
            basis=self.basis.basis,
            rank=self.basis.rank,
            scale_by_norm=self.basis.scale_by_norm,
            n_action_samples=self.sampler.n_action_samples,
            action_bank_size=self.sampler.bank_size,
            n_critics=self.n_critics,
            n_agents=self.n_agents,
            share_parameters=self.share_parameters,
            agent_id=self.agent_id,
            lr_schedule=self._dummy_schedule,
            optimizer_class=self.optimizer_class,
            optimizer_kwargs=self.optimizer_kwargs,
        )
        return data

    def coefficients(self, obs: th.Tensor, target: bool = False) -> th.Tensor:
        """Basis coefficients ``[B, n_critics, n_agents, n_terms]`` of observations ``[B, n_agents, obs_dim]``."""
        batch = obs.shape[0]
        x = obs.reshape(batch, self.n_agents, self.obs_dim).float()
        if self.agent_id:
            x = th.cat([x, one_hot_ids(batch, self.n_agents, x)], dim=-1)
        net = self.q_net_target if target else self.q_net
        if self.share_parameters:  # agents are batch rows; members are the critics
            return net(x.unsqueeze(-2)).transpose(1, 2)
        x = x.unsqueeze(1).expand(batch, self.n_critics, self.n_agents, x.shape[-1])
        out = net(x.reshape(batch, self.n_critics * self.n_agents, -1))
        return out.reshape(batch, self.n_critics, self.n_agents, -1)

    def q_values(self, obs: th.Tensor, actions: th.Tensor, target: bool = False) -> th.Tensor:
        """``Q`` of each critic and agent, ``[B, n_critics, n_agents]``, for scaled actions ``[B, n_agents, d]``."""
        features = self.basis(actions.reshape(obs.shape[0], self.n_agents, self.action_dim).float())
        return (self.coefficients(obs, target) * features.unsqueeze(1)).sum(dim=-1)

    def greedy(
        self, obs: th.Tensor, target: bool = False, deterministic: bool = False
    ) -> tuple[th.Tensor, th.Tensor]:
        """Best sampled action per agent and its value.

        All states and agents share one sampled set (the fixed evaluation set when
        ``deterministic``); with twin critics the min over critics is maximised.

        :return: scaled actions ``[B, n_agents, d]`` and values ``[B, n_agents]``
        """
        actions, features = self.sampler.evaluation_set() if deterministic else self.sampler.sample()
        values, best = self._critic_min(self.coefficients(obs, target) @ features.T).max(dim=-1)
        return actions[best], values

    def next_values(self, obs: th.Tensor, double_q: bool = False) -> th.Tensor:
        """Bootstrap values ``[B, n_agents]`` of next observations, over one shared sampled set.

        Q-learning takes the target network's max. With ``double_q`` the online network picks
        the action and the target network values it (double Q-learning, van Hasselt et al.,
        2016), which removes most of the max's upward bias over a thousand noisy samples.
        """
        if not double_q:
            return self.greedy(obs, target=True)[1]
        _, features = self.sampler.sample()
        best = self._critic_min(self.coefficients(obs) @ features.T).argmax(dim=-1, keepdim=True)
        return self._critic_min(self.coefficients(obs, target=True) @ features.T).gather(-1, best).squeeze(-1)

    def _critic_min(self, q: th.Tensor) -> th.Tensor:
        """``[B, n_critics, ...] -> [B, ...]``: the min over twin critics (the only critic when one)."""
        return q[:, 0] if self.n_critics == 1 else q.min(dim=1).values

    def forward(self, obs: th.Tensor, deterministic: bool = True) -> th.Tensor:
        return self._predict(obs, deterministic=deterministic)

    def _predict(self, observation: PyTorchObs, deterministic: bool = True) -> th.Tensor:
        obs = agent_rows(observation, self.n_agents, self.obs_dim)  # type: ignore[arg-type]
        actions, _ = self.greedy(obs, deterministic=deterministic)
        return actions.reshape(-1, self.action_dim)

    def set_training_mode(self, mode: bool) -> None:
        self.q_net.train(mode)
        self.training = mode


MlpQFunctional = QFunctionalPolicy
MlpPolicy = QFunctionalPolicy
