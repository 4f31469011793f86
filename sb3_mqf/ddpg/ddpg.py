"""IDDPG and CDDPG: SB3's own ``DDPG`` on the agents and the central layout.

The paper's DDPG baselines are plain DDPG run two ways:

- **IDDPG** on the agents layout: every agent of every copy is one VecEnv
  index, each agent learning from its own observation, action and reward
  (independent learners). With ``share_parameters=False`` (the default, the
  paper's setting) every agent has its own actor and critic
  (:class:`~sb3_mqf.ddpg.policies.PerAgentDDPGPolicy`, evaluated batched across
  agents), trained on joint samples flattened to agent rows
  (:class:`~sb3_mqf.common.buffers.AgentRowsReplayBuffer`); with
  ``share_parameters=True`` it is SB3's DDPG as is, one actor and one critic
  over all VecEnv indices.
- **CDDPG** on the central layout: one joint agent per copy whose observation
  and action are the concatenations over agents and whose reward is the team
  reward.

Nothing of DDPG is reimplemented: both classes are thin subclasses of
:class:`stable_baselines3.DDPG` (its policy class, its ``train()``) that check
the layout, default to the paper's hyperparameters and exploration
(Ornstein-Uhlenbeck noise), and let the actor and the critic have different
learning rates and hidden activations, as in the paper's appendix (actor 2.5e-5
with tanh, critic 2.5e-4 with ReLU, 2 x 256). Team episode statistics come from
the layouts (``info["episode"]`` once per copy), so ``rollout/ep_rew_mean`` is
the team return, as for the QF family.
"""

from __future__ import annotations

from typing import Any, ClassVar, cast

import torch as th
from gymnasium import spaces
from stable_baselines3 import DDPG
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.td3.policies import TD3Policy
from torch import nn

from sb3_mqf.common.buffers import AgentRowsReplayBuffer
from sb3_mqf.common.torch_layers import hidden_sizes
from sb3_mqf.common.utils import (
    BudgetChecks,
    CriticLearningRate,
    SameClassOnLoad,
    check_action_space,
    check_noise,
    check_off_policy_args,
    make_action_noise,
    require_agents_layout,
)
from sb3_mqf.ddpg.policies import DDPGPolicy, MlpPolicy, PerAgentDDPGPolicy
from sb3_mqf.envs.env_util import resolve_env


class _LayoutDDPG(SameClassOnLoad, BudgetChecks, CriticLearningRate, DDPG):
    """SB3's DDPG on one multi-agent layout, with the paper's defaults and a separate critic learning rate.

    :param policy: ``"MlpPolicy"`` (see ``policy_aliases``; CDDPG's is :class:`DDPGPolicy`) or a
        ``TD3Policy`` subclass
    :param env: a VecEnv of this class's ``layout`` or a scenario id (built with one copy)
    :param learning_rate: actor learning rate (paper: 2.5e-5)
    :param critic_learning_rate: critic learning rate (paper: 2.5e-4, ten times the
        actor's); ``None`` uses ``learning_rate`` for both, as SB3 does
    :param buffer_size: replay buffer size, in VecEnv-index transitions (paper: 5e5)
    :param learning_starts: uniformly random VecEnv-index transitions before learning (paper: 1e4)
    :param batch_size: minibatch size (paper: 512): VecEnv-index transitions per gradient
        step, SB3's meaning; per-agent IDDPG reads joint transitions (see :class:`IDDPG`)
    :param tau: soft target update coefficient (paper: 0.005)
    :param gamma: discount factor (paper: 0.99)
    :param train_freq: environment steps between updates; ``None``: the paper's
        ``steps_per_update`` for this algorithm (``paper_train_freq``: IDDPG 50, CDDPG 10)
    :param gradient_steps: gradient steps per update (the paper's reference code: 1)
    :param action_noise: exploration noise; ``None`` builds one from ``noise_type`` and ``noise_std``
    :param noise_type: ``"ornstein-uhlenbeck"`` (paper), ``"normal"`` or ``None`` (no
        noise), used only when ``action_noise`` is ``None``
    :param noise_std: sigma of the default noise in the scaled ``[-1, 1]`` action space
    :param replay_buffer_class: replay buffer class (SB3's ``ReplayBuffer`` by default)
    :param replay_buffer_kwargs: keyword arguments of the replay buffer
    :param optimize_memory_usage: SB3's memory-efficient replay buffer variant
    :param tensorboard_log: TensorBoard log folder
    :param policy_kwargs: policy keyword arguments; the paper's ``net_arch=[256, 256]``,
        ``activation_fn=nn.ReLU`` (critic) and ``actor_activation_fn=nn.Tanh`` are the
        defaults, each overridable
    :param verbose: 0 none, 1 info, 2 debug
    :param seed: random seed (also seeds the env built from an id)
    :param device: torch device
    :param _init_setup_model: build the networks at construction
    """

    layout: ClassVar[str]
    paper_train_freq: ClassVar[int]
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MlpPolicy}

    def __init__(
        self,
        policy: str | type[TD3Policy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 2.5e-5,
        critic_learning_rate: float | Schedule | None = 2.5e-4,
        buffer_size: int = 500_000,
        learning_starts: int = 10_000,
        batch_size: int = 512,
        tau: float = 0.005,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] | None = None,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        noise_type: str | None = "ornstein-uhlenbeck",
        noise_std: float = 0.15,
        replay_buffer_class: type | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        algo = type(self).__name__
        check_off_policy_args(buffer_size, learning_starts, batch_size, tau, gamma, gradient_steps)
        env = resolve_env(env, self.layout, algo, seed)
        assert not isinstance(env, str)  # resolve_env built the id's VecEnv
        if env is not None:
            self._check_env(env)
            check_action_space(env.action_space, algo)
        if env is not None and action_noise is None:
            box = cast(spaces.Box, env.action_space)  # check_action_space refused any other
            action_noise = make_action_noise(noise_type, noise_std, box)  # checks the settings
        else:
            check_noise(noise_type, noise_std)
        if train_freq is None:
            train_freq = self.paper_train_freq
        self.critic_learning_rate = critic_learning_rate
        self.noise_type = noise_type
        self.noise_std = noise_std
        policy_kwargs = {"net_arch": [256, 256], "activation_fn": nn.ReLU, **dict(policy_kwargs or {})}
        net_arch = policy_kwargs["net_arch"]  # SB3's form: one list, or {"pi": [...], "qf": [...]}
        for sizes in net_arch.values() if isinstance(net_arch, dict) else [net_arch]:
            hidden_sizes(sizes)
        policy_class = self.policy_aliases.get(policy, policy) if isinstance(policy, str) else policy
        if isinstance(policy_class, type) and issubclass(policy_class, DDPGPolicy):
            policy_kwargs.setdefault("actor_activation_fn", nn.Tanh)
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=batch_size,
            tau=tau,
            gamma=gamma,
            train_freq=train_freq,
            gradient_steps=gradient_steps,
            action_noise=action_noise,
            replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=_init_setup_model,
        )

    def _check_env(self, env: Any) -> None:
        """Refuse an env of the wrong kind (the other layout is refused by ``resolve_env``).

        :param env: the resolved env
        """

    @property
    def critic_optimizer(self) -> th.optim.Optimizer:
        return self.critic.optimizer


class IDDPG(_LayoutDDPG):
    """Independent DDPG: SB3's ``DDPG`` on the agents layout.

    Each agent learns from its own observation, action, reward and terminal flag.
    Takes :class:`_LayoutDDPG`'s arguments, whose defaults are the paper's 2A2L / 5A5L
    values (``train_freq`` 50, the paper's ``steps_per_update``), plus:

    :param policy: ``"MlpPolicy"`` (:class:`~sb3_mqf.ddpg.policies.PerAgentDDPGPolicy`, or
        :class:`~sb3_mqf.ddpg.policies.DDPGPolicy` with ``share_parameters=True``) or a
        ``TD3Policy`` subclass
    :param share_parameters: what ``"MlpPolicy"`` builds.

        - ``False`` (default, the paper's setting and its reference code's): one actor
          and one critic per agent (:class:`~sb3_mqf.ddpg.policies.PerAgentDDPGPolicy`),
          trained by SB3's unchanged ``train()`` on
          :class:`~sb3_mqf.common.buffers.AgentRowsReplayBuffer` samples. ``batch_size``
          then counts JOINT transitions (one copy at one time step): each step every
          agent's networks get ``batch_size`` rows of their own agent, as from the
          paper's per-agent buffers, and SB3's losses average over all
          ``batch_size * n_agents`` rows (so each agent's gradient is ``1 / n_agents``
          of its own mean loss's, a scale Adam's steps do not depend on).
        - ``True``: SB3's DDPG as is (:class:`~sb3_mqf.ddpg.policies.DDPGPolicy`, SB3's
          ``ReplayBuffer``): one actor and one critic trained on every agent's
          transitions; ``batch_size`` counts agent transitions, each from a random agent.

        A policy class passed as ``policy`` decides itself: a ``PerAgentDDPGPolicy``
        subclass has one network per agent, any other ``TD3Policy`` is shared.
        ``self.share_parameters`` says which the model has.

    A per-agent policy needs a replay buffer that returns agent rows in agent order:
    ``replay_buffer_class`` is :class:`~sb3_mqf.common.buffers.AgentRowsReplayBuffer`
    (or a subclass of it).

    Timesteps count agent transitions, ``train_freq`` and ``gradient_steps`` environment steps
    (:func:`~sb3_mqf.common.utils.indices_per_copy`); ``buffer_size`` and ``learning_starts``
    count agent transitions in both settings.
    """

    layout = "agents"
    paper_train_freq = 50
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": PerAgentDDPGPolicy}

    def __init__(
        self,
        policy: str | type[TD3Policy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 2.5e-5,
        critic_learning_rate: float | Schedule | None = 2.5e-4,
        buffer_size: int = 500_000,
        learning_starts: int = 10_000,
        batch_size: int = 512,
        tau: float = 0.005,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] | None = None,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        noise_type: str | None = "ornstein-uhlenbeck",
        noise_std: float = 0.15,
        share_parameters: bool = False,
        replay_buffer_class: type | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        algo = type(self).__name__
        env = resolve_env(env, self.layout, algo, seed)
        if policy == "MlpPolicy" and share_parameters:
            policy = DDPGPolicy  # SB3's DDPG as is
        policy_class = self.policy_aliases.get(policy, policy) if isinstance(policy, str) else policy
        per_agent = isinstance(policy_class, type) and issubclass(policy_class, PerAgentDDPGPolicy)
        if per_agent:
            if replay_buffer_class is None:
                replay_buffer_class = AgentRowsReplayBuffer
            elif not issubclass(replay_buffer_class, AgentRowsReplayBuffer):
                raise ValueError(
                    f"{algo} with one actor and critic per agent needs replay_buffer_class="
                    f"AgentRowsReplayBuffer (rows in agent order), got {replay_buffer_class.__name__}"
                )
            if env is not None:
                n_agents = require_agents_layout(env, algo)
                policy_kwargs = {**(policy_kwargs or {}), "n_agents": n_agents}
                replay_buffer_kwargs = {**(replay_buffer_kwargs or {}), "n_agents": n_agents}
        self.share_parameters = not per_agent
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            critic_learning_rate=critic_learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=batch_size,
            tau=tau,
            gamma=gamma,
            train_freq=train_freq,
            gradient_steps=gradient_steps,
            action_noise=action_noise,
            noise_type=noise_type,
            noise_std=noise_std,
            replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=_init_setup_model,
        )

    def _check_env(self, env: Any) -> None:
        require_agents_layout(env, type(self).__name__)


class CDDPG(_LayoutDDPG):
    """Centralised DDPG: SB3's ``DDPG`` on the central layout.

    One actor over the concatenated observations that outputs the joint action,
    and one critic of the team reward. Takes :class:`_LayoutDDPG`'s arguments;
    ``env`` is a central-layout VecEnv (``make_vec_env(id, layout="central")``), a
    scenario id, or any single-agent env (where DDPG runs as is). The paper's
    ``steps_per_update`` for CDDPG is 10, the default ``train_freq``.
    """

    layout = "central"
    paper_train_freq = 10
