"""Joint replay: samples whole joint transitions of the agents layout.

On the agents layout (:class:`sb3_mqf.common.vec_env.MultiAgentVecEnv`) every
agent of every copy is one VecEnv index, ``index = copy * n_agents + agent``,
and SB3's ``ReplayBuffer`` already stores one row per time step with one
column per index. :class:`JointReplayBuffer` keeps that storage (and ``add``)
unchanged and only changes sampling: a sample is ONE copy at ONE time step with
ALL of its agents, so that a mixer combines Q-values of agents that really
acted together. (The paper's reference code keeps one buffer per agent and
draws each agent's minibatch indices independently, so the values it sums
into the team value come from different time steps.)

:class:`AgentRowsReplayBuffer` returns the same samples flattened to one row per
agent, in SB3's ``ReplayBufferSamples``, for per-agent networks trained by SB3's
own update (IDDPG).
"""

from __future__ import annotations

from typing import NamedTuple, cast

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize


class JointReplayBufferSamples(NamedTuple):
    """A batch of joint transitions; row ``b`` is one copy at one time step.

    :param observations: ``[B, n_agents, *obs_shape]``
    :param actions: ``[B, n_agents, action_dim]``
    :param next_observations: ``[B, n_agents, *obs_shape]``
    :param rewards: per-agent rewards, ``[B, n_agents]`` (the team reward is the
        algorithm's ``rewards.sum(1)``)
    :param dones: the copy's terminal flag, ``[B, 1]``: 1 when any agent's
        episode ended by termination (time-limit truncations removed, as SB3 does)
    :param agent_dones: each agent's own terminal flag ``done * (1 - timeout)``,
        ``[B, n_agents]`` (for per-agent targets, e.g. MADDPG with individual rewards)
    """

    observations: th.Tensor
    actions: th.Tensor
    next_observations: th.Tensor
    rewards: th.Tensor
    dones: th.Tensor
    agent_dones: th.Tensor


class JointReplayBuffer(ReplayBuffer):
    """SB3 ``ReplayBuffer`` on the agents layout whose samples are joint transitions.

    Storage is SB3's: ``[buffer_size // n_envs, n_envs, ...]`` arrays filled by
    the unchanged ``add``. So ``buffer_size`` means what it means in SB3, the
    total number of per-index transitions kept; the buffer keeps the last
    ``buffer_size // n_envs`` time steps of every copy, i.e.
    ``(buffer_size // n_envs) * n_copies`` joint transitions.

    Supported as in SB3: ``VecNormalize`` (pass it as ``env`` to :meth:`sample`;
    observations and rewards are normalised elementwise, per agent),
    ``handle_timeout_termination`` (``TimeLimit.truncated`` in the infos, which
    the agents layout sets per agent), and ``optimize_memory_usage`` (which SB3
    only allows with ``handle_timeout_termination=False``).

    :param buffer_size: total transitions kept over all VecEnv indices (SB3's meaning)
    :param observation_space: one agent's observation space (the agents layout's)
    :param action_space: one agent's action space
    :param device: torch device of the sampled tensors
    :param n_envs: number of VecEnv indices of the agents layout, ``n_copies * n_agents``
    :param optimize_memory_usage: SB3's memory-efficient variant (next observations
        read from the following row)
    :param handle_timeout_termination: remove time-limit truncations from the
        terminal flags, so that truncated episodes bootstrap
    :param n_agents: agents per copy; indices ``c * n_agents .. c * n_agents + n_agents - 1``
        are copy ``c``'s agents in agent order
    :raises ValueError: when ``n_envs`` is not a positive multiple of ``n_agents``
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        *,
        n_agents: int,
    ):
        if n_agents < 1:
            raise ValueError(f"n_agents must be >= 1, got {n_agents}")
        if n_envs % n_agents != 0:
            raise ValueError(
                f"n_envs={n_envs} is not a multiple of n_agents={n_agents}: the agents layout has "
                "n_copies * n_agents VecEnv indices"
            )
        super().__init__(
            buffer_size,
            observation_space,
            action_space,
            device=device,
            n_envs=n_envs,
            optimize_memory_usage=optimize_memory_usage,
            handle_timeout_termination=handle_timeout_termination,
        )
        self.n_agents = int(n_agents)

    @property
    def n_copies(self) -> int:
        """Number of environment copies, ``n_envs // n_agents``."""
        return self.n_envs // self.n_agents

    def sample(  # type: ignore[override]  # SB3's returns ReplayBufferSamples; joint ones here
        self, batch_size: int, env: VecNormalize | None = None
    ) -> JointReplayBufferSamples:
        """Sample ``batch_size`` joint transitions (time step and copy uniformly, with replacement).

        :param batch_size: number of joint transitions
        :param env: the ``VecNormalize`` wrapper to normalise observations and
            rewards with, as in SB3; ``None`` for raw values
        :return: a :class:`JointReplayBufferSamples` of torch tensors on ``self.device``
        """
        return cast(JointReplayBufferSamples, super().sample(batch_size, env=env))  # our _get_samples

    def sample_per_agent(self, batch_size: int, env: VecNormalize | None = None) -> JointReplayBufferSamples:
        """Sample ``batch_size`` rows in which each agent's transition is drawn on its own.

        Agent ``i`` of row ``b`` comes from its own uniformly drawn time step and copy, as
        if each agent had its own buffer (the authors' code). A row is then no joint
        transition: ``dones`` is any agent's flag, ``agent_dones`` each agent's own.

        :param batch_size: number of rows (each agent gets ``batch_size`` transitions)
        :param env: the ``VecNormalize`` wrapper, as in :meth:`sample`
        """
        shape = (batch_size, self.n_agents)
        if self.optimize_memory_usage and self.full:  # SB3's rule: skip the row being overwritten
            batch_inds = (np.random.randint(1, self.buffer_size, size=shape) + self.pos) % self.buffer_size
        else:
            batch_inds = np.random.randint(0, self.buffer_size if self.full else self.pos, size=shape)
        return self._get_samples(batch_inds, env=env)

    def _get_samples(  # type: ignore[override]  # joint samples, as sample
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> JointReplayBufferSamples:
        """Gather the rows: time ``batch_inds[b]``, copy drawn here, all agents of that copy.

        :param batch_inds: time indices ``[B]`` chosen by SB3's ``sample`` (it skips the
            invalid row under ``optimize_memory_usage``), or ``[B, n_agents]``, one per agent
            (:meth:`sample_per_agent`; each agent's copy is then drawn on its own too)
        :param env: optional ``VecNormalize`` for the observations and rewards
        """
        batch_inds = np.asarray(batch_inds)
        copies = np.random.randint(0, self.n_copies, size=batch_inds.shape)  # [B] or [B, n_agents]
        env_inds = copies.reshape(len(batch_inds), -1) * self.n_agents + np.arange(
            self.n_agents
        )  # [B, n_agents]
        t = batch_inds.reshape(len(batch_inds), -1)  # [B, 1] (broadcasts against env_inds) or [B, n_agents]

        if self.optimize_memory_usage:
            next_obs = self.observations[(t + 1) % self.buffer_size, env_inds]
        else:
            next_obs = self.next_observations[t, env_inds]
        agent_dones = self.dones[t, env_inds] * (1.0 - self.timeouts[t, env_inds])  # [B, n_agents]

        # Box observations only (the agents' layout), so normalising keeps an array.
        data = (
            cast(np.ndarray, self._normalize_obs(self.observations[t, env_inds], env)),
            self.actions[t, env_inds],
            cast(np.ndarray, self._normalize_obs(next_obs, env)),
            self._normalize_reward(self.rewards[t, env_inds], env),
            agent_dones.max(axis=1, keepdims=True),
            agent_dones,
        )
        return JointReplayBufferSamples(*tuple(map(self.to_torch, data)))


class AgentRowsReplayBuffer(JointReplayBuffer):
    """:class:`JointReplayBuffer` whose joint transitions come back as SB3 ``ReplayBufferSamples`` of agent rows.

    For per-agent networks trained by SB3's own ``train()`` (IDDPG with one actor and
    one critic per agent): a sample of ``B`` joint transitions is flattened to
    ``B * n_agents`` rows, joint transition by joint transition, so that row
    ``b * n_agents + i`` is agent ``i``'s and a policy reads the agent of a row from
    its position (as it reads the copy-major rows of the agents layout when acting).
    Every row carries its agent's own reward and own terminal flag (time-limit
    truncations removed), i.e. independent learners on joint samples.

    Takes :class:`JointReplayBuffer`'s arguments; storage, ``add`` and ``buffer_size``
    are SB3's.
    """

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> ReplayBufferSamples:  # type: ignore[override]
        """Sample ``batch_size`` joint transitions as ``batch_size * n_agents`` agent rows.

        :param batch_size: number of joint transitions (so each agent gets ``batch_size`` rows)
        :param env: the ``VecNormalize`` wrapper to normalise observations and rewards with
        :return: SB3's ``ReplayBufferSamples``: observations ``[B * n_agents, *obs_shape]``,
            actions ``[B * n_agents, action_dim]``, rewards and dones ``[B * n_agents, 1]``
        """
        return cast(ReplayBufferSamples, super().sample(batch_size, env=env))  # our _get_samples

    def _get_samples(  # type: ignore[override]
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> ReplayBufferSamples:
        joint = super()._get_samples(batch_inds, env=env)
        rows = len(batch_inds) * self.n_agents
        return ReplayBufferSamples(
            observations=joint.observations.reshape(rows, *joint.observations.shape[2:]),
            actions=joint.actions.reshape(rows, -1),
            next_observations=joint.next_observations.reshape(rows, *joint.next_observations.shape[2:]),
            dones=joint.agent_dones.reshape(rows, 1),
            rewards=joint.rewards.reshape(rows, 1),
        )
