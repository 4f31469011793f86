"""The base of every policy here: it acts for ``n_agents`` agents at once on ``[batch, n_agents, ...]`` tensors.

On the agents layout a VecEnv's observation rows are copy-major, ``n_agents``
consecutive rows per copy; a policy sees them as ``[copies, n_agents, obs_dim]``
and so evaluates every agent's network in one batched call (``n_agents = 1`` for
single-agent and centralised algorithms). Actions are in the scaled ``[-1, 1]``
space (``squash_output=True``: SB3 rescales what ``predict`` returns to the env's box).
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence
from typing import Any, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import PyTorchObs
from torch import nn

from sb3_mqf.common.torch_layers import hidden_sizes

ModuleT = TypeVar("ModuleT", bound=nn.Module)


def agent_rows(observation: Any, n_agents: int) -> tuple[Any, list[str] | None]:
    """A PettingZoo dict of agent observations (a raw ``ParallelEnv``'s ``reset`` / ``step``) as
    the agents layout's rows, in the dict's order (PettingZoo's ``env.agents``), with the names;
    anything else passes unchanged, with ``None``.

    :raises ValueError: when the dict does not hold one observation per agent of the policy
    """
    if not isinstance(observation, dict):
        return observation, None
    names = list(observation)
    if len(names) != n_agents:
        want = (
            "one joint observation: np.concatenate([obs[a] for a in env.possible_agents])"
            if n_agents == 1
            else f"the observations of its {n_agents} agents"
        )
        raise ValueError(
            f"predict got a dict of {len(names)} agents' observations {names}; this policy takes {want}"
        )
    return np.stack([np.asarray(observation[name], dtype=np.float32) for name in names]), names


class AgentsPolicy(BasePolicy):
    """What the Q-functional and MADDPG policies share: agents, network settings, acting on agent rows.

    :param observation_space: one agent's observation space
    :param action_space: one agent's (bounded Box) action space
    :param net_arch: hidden layers of every network
    :param activation_fn: hidden activation of every network
    :param n_agents: agents whose observations arrive together (copy-major rows)
    :param share_parameters: one network per role for all agents, or one per agent
    :param agent_id: append a one-hot agent id to each agent's observation (lets shared
        networks behave differently per agent)
    :param optimizer_class: optimizer class
    :param optimizer_kwargs: optimizer keyword arguments besides the learning rate
    """

    def __init__(
        self,
        observation_space: spaces.Box,
        action_space: spaces.Box,
        net_arch: Sequence[int],
        activation_fn: type[nn.Module],
        n_agents: int,
        share_parameters: bool,
        agent_id: bool,
        optimizer_class: type[th.optim.Optimizer],
        optimizer_kwargs: dict[str, Any] | None,
    ):
        super().__init__(
            observation_space,
            action_space,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            squash_output=True,
        )
        if not isinstance(n_agents, int) or n_agents < 1:
            raise ValueError(f"n_agents must be an integer >= 1, got {n_agents!r}")
        self.net_arch = hidden_sizes(net_arch)
        self.activation_fn = activation_fn
        self.n_agents = n_agents
        self.share_parameters = share_parameters
        self.agent_id = agent_id
        self.obs_dim = int(np.prod(observation_space.shape))
        self.action_dim = int(np.prod(action_space.shape))

    @property
    def agent_input_dim(self) -> int:
        """Size of one agent's network input: its observation, plus the one-hot id with ``agent_id``."""
        return self.obs_dim + (self.n_agents if self.agent_id else 0)

    def one_hot_ids(self, batch: int, like: th.Tensor) -> th.Tensor:
        """One-hot agent ids ``[batch, n_agents, n_agents]`` with ``like``'s device and dtype."""
        return th.eye(self.n_agents, device=like.device, dtype=like.dtype).expand(batch, -1, -1)

    def agent_inputs(self, obs: th.Tensor) -> th.Tensor:
        """Each agent's network input ``[B, n_agents, agent_input_dim]`` of observations ``[B, n_agents, ...]``."""
        batch = obs.shape[0]
        x = obs.reshape(batch, self.n_agents, self.obs_dim).float()
        return th.cat([x, self.one_hot_ids(batch, x)], dim=-1) if self.agent_id else x

    @staticmethod
    def frozen_copy(target: ModuleT, source: nn.Module) -> ModuleT:
        """Make ``target`` a copy of ``source`` that no optimizer trains (a target network)."""
        target.load_state_dict(source.state_dict())
        target.requires_grad_(False)
        return target

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            net_arch=self.net_arch,
            activation_fn=self.activation_fn,
            n_agents=self.n_agents,
            share_parameters=self.share_parameters,
            agent_id=self.agent_id,
            lr_schedule=self._dummy_schedule,
            optimizer_class=self.optimizer_class,
            optimizer_kwargs=self.optimizer_kwargs,
        )
        return data

    @abstractmethod
    def act(self, obs: th.Tensor, deterministic: bool) -> th.Tensor:
        """Scaled actions ``[B, n_agents, action_dim]`` of observations ``[B, n_agents, obs_dim]``."""

    def predict(  # type: ignore[override]  # SB3's returns an array; a dict of agents gets a dict
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray | dict[str, np.ndarray], tuple[np.ndarray, ...] | None]:
        """SB3's ``predict``; a PettingZoo dict of agent observations gets a dict of actions back."""
        rows, names = agent_rows(observation, self.n_agents)
        actions, state = super().predict(rows, state, episode_start, deterministic)
        return (dict(zip(names, actions, strict=True)) if names else actions), state

    def forward(self, obs: th.Tensor, deterministic: bool = True) -> th.Tensor:
        return self._predict(obs, deterministic=deterministic)

    def _predict(self, observation: PyTorchObs, deterministic: bool = True) -> th.Tensor:
        """Actions of copy-major VecEnv observation rows (``n_agents`` consecutive rows per copy).

        :raises ValueError: when the rows do not hold whole copies
        """
        obs = observation.reshape(-1, self.obs_dim)  # type: ignore[union-attr]
        if obs.shape[0] % self.n_agents:
            raise ValueError(
                f"this policy acts for {self.n_agents} agents at once: expected a multiple of {self.n_agents} "
                f"observation rows (copy-major, as the agents layout gives them), got {obs.shape[0]}"
            )
        return self.act(obs.reshape(-1, self.n_agents, self.obs_dim), deterministic).reshape(
            -1, self.action_dim
        )
