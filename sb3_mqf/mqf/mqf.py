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
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import polyak_update

from sb3_mqf.iqf.iqf import IQF
from sb3_mqf.mqf.policies import MixedQFunctionalPolicy, MlpMixedQFunctional, MlpPolicy, MlpQFunctional
from sb3_mqf.qf.qf import AgentBatch

#: how a row's agents' terminal flags make the mixed target's flag
MIXED_TERMINALS = ("any", "all")


class MQF(IQF):
    """Mixed Q-functionals on the agents layout.

    The team reward is ``sum_i r_i``, the paper's "sum of agents' rewards" (an env's
    ``team_return_weight`` scales only the reported team return); the global state the
    mixer sees is the concatenation of all agents' observations, standardised with
    running statistics by default for QMIX (``normalize_state``). Timesteps count
    agent transitions (:func:`~sb3_mqf.common.utils.indices_per_copy`).

    :param policy: ``"MlpQFunctional"`` (aliases ``"MlpMixedQFunctional"``, ``"MlpPolicy"``) or a
        :class:`~sb3_mqf.mqf.policies.MixedQFunctionalPolicy` subclass
    :param env: an agents-layout VecEnv (``make_vec_env(id, layout="agents")``) or a scenario id
    :param mixer: ``"vdn"`` (sum) or ``"qmix"`` (state-conditioned monotonic mixing network)
    :param mixer_kwargs: mixer options, e.g. ``dict(embed_dim=32, hypernet_embed=64)`` for QMIX
    :param independent_minibatches: draw each agent's rows of a minibatch on their own (time
        step and copy), as the authors' per-agent buffers do, instead of one joint transition
        per row; the mixed values, targets and rewards then combine different time steps.
        Its fixed point is each agent's own Q on its own reward (independent learning).
        Emulates the authors' code (which only sums) for the ablation; never a default; VDN only
    :param mixed_terminal: terminal flag of a row of the mixed target: ``"any"`` agent's
        (default; all agents of a joint transition end together) or ``"all"`` agents', the
        authors' ``torch.all(Dones)``, which over independently drawn rows is almost never set
    :param normalize_state: standardise the mixer's global state with running statistics,
        updated from every training batch, clipped to ``+-5``, saved with the model and frozen
        outside training (:class:`~sb3_mqf.common.mixers.RunningStateNorm`). ``None`` (default):
        on for QMIX, off for VDN (which ignores the state)
    :param learning_rate: Adam learning rate of agents and mixer, constant or schedule
    :param buffer_size: replay buffer size, in agent transitions
    :param learning_starts: uniformly random agent transitions before learning starts
    :param batch_size: joint transitions per minibatch
    :param tau: soft target update coefficient of agents and mixer
    :param target_update_interval: ``None`` (default): soft updates with ``tau`` after every
        gradient step; an int: copy agents and mixer to their targets every that many
        VecEnv steps instead (see :class:`~sb3_mqf.qf.qf.QF`)
    :param gamma: discount factor
    :param train_freq: update the model every ``train_freq`` environment steps
    :param gradient_steps: gradient steps per update
    :param action_noise: SB3 action noise added to each agent's greedy action in the scaled space
    :param share_parameters: one coefficient network for all agents, or one per agent (``False``,
        the default: the paper's setting)
    :param agent_id: append a one-hot agent id to each agent's observation
    :param exploration_fraction: fraction of training over which epsilon decays linearly
    :param exploration_initial_eps: initial probability of a uniformly random action, per agent
    :param exploration_final_eps: final probability of a uniformly random action, per agent
    :param loss: ``"mse"`` or ``"huber"``
    :param max_grad_norm: clip the gradient norm to this value (``None``: no clipping)
    :param double_q: bootstrap with double Q-learning (see :class:`~sb3_mqf.qf.qf.QF`)
    :param stats_window_size: episodes averaged for the rollout logs
    :param tensorboard_log: TensorBoard log folder
    :param policy_kwargs: policy keyword arguments (``net_arch``, ``basis``, ``rank``, ...)
    :param verbose: 0 none, 1 info, 2 debug
    :param seed: random seed (also seeds the env built from an id)
    :param device: torch device
    :param _init_setup_model: build the networks at construction
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpQFunctional": MlpQFunctional,
        "MlpMixedQFunctional": MlpMixedQFunctional,
        "MlpPolicy": MlpPolicy,
    }
    policy: MixedQFunctionalPolicy

    def __init__(
        self,
        policy: str | type[MixedQFunctionalPolicy],
        env: GymEnv | str,
        mixer: str = "vdn",
        mixer_kwargs: dict[str, Any] | None = None,
        independent_minibatches: bool = False,
        mixed_terminal: str = "any",
        normalize_state: bool | None = None,
        learning_rate: float | Schedule = 1e-3,
        buffer_size: int = 500_000,
        learning_starts: int = 10_000,
        batch_size: int = 512,
        tau: float = 0.005,
        target_update_interval: int | None = None,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        share_parameters: bool = False,
        agent_id: bool = False,
        exploration_fraction: float = 0.1,
        exploration_initial_eps: float = 1.0,
        exploration_final_eps: float = 0.05,
        loss: str = "mse",
        max_grad_norm: float | None = None,
        double_q: bool = False,
        reward_clip: float | None = None,
        exploration_episode_power: float | None = None,
        warmup_policy: str = "uniform",
        stored_action_scale: float = 1.0,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        if mixed_terminal not in MIXED_TERMINALS:
            raise ValueError(
                f"Unknown mixed_terminal {mixed_terminal!r}: valid ones are {', '.join(MIXED_TERMINALS)}"
            )
        if independent_minibatches and mixer != "vdn":
            # The authors' code sums (mix_sum) and has no QMIX; a mixer's state would join rows of
            # different time steps, a state that never occurred.
            raise ValueError(
                f"independent_minibatches=True with mixer={mixer!r}: it emulates the authors' summed "
                "update, so it needs mixer='vdn'"
            )
        self.independent_minibatches = bool(independent_minibatches)
        self.mixed_terminal = mixed_terminal
        self.normalize_state = mixer == "qmix" if normalize_state is None else bool(normalize_state)
        policy_kwargs = {
            **(policy_kwargs or {}),
            "mixer": mixer,
            "mixer_kwargs": dict(mixer_kwargs or {}),
            "normalize_state": self.normalize_state,
        }
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=batch_size,
            tau=tau,
            target_update_interval=target_update_interval,
            gamma=gamma,
            train_freq=train_freq,
            gradient_steps=gradient_steps,
            action_noise=action_noise,
            replay_buffer_kwargs=replay_buffer_kwargs,
            share_parameters=share_parameters,
            agent_id=agent_id,
            exploration_fraction=exploration_fraction,
            exploration_initial_eps=exploration_initial_eps,
            exploration_final_eps=exploration_final_eps,
            loss=loss,
            max_grad_norm=max_grad_norm,
            double_q=double_q,
            reward_clip=reward_clip,
            exploration_episode_power=exploration_episode_power,
            warmup_policy=warmup_policy,
            stored_action_scale=stored_action_scale,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=_init_setup_model,
        )

    def _predictions_and_targets(self, batch: AgentBatch) -> tuple[th.Tensor, th.Tensor]:
        """``Q_tot`` ``[B, n_critics, 1]`` and the team target ``y`` ``[B, 1, 1]``."""
        size = batch.observations.shape[0]
        states = batch.observations.reshape(size, -1)
        next_states = batch.next_observations.reshape(size, -1)
        team_rewards = batch.rewards.sum(dim=1, keepdim=True)  # [B, 1]
        if self.mixed_terminal == "any":
            dones = batch.agent_dones.amax(dim=1, keepdim=True)
        else:
            dones = batch.agent_dones.amin(dim=1, keepdim=True)
        if self.policy.training:
            self.policy.update_state_norm(states)
        with th.no_grad():
            next_values = self.policy.next_values(batch.next_observations, self.double_q)  # [B, N]
            next_total = self.policy.mix(next_values, next_states, target=True)  # [B, 1]
            targets = team_rewards + (1.0 - dones) * batch.discounts * next_total
        q_total = self.policy.mix(
            self.policy.q_values(batch.observations, batch.actions), states
        )  # [B, C, 1]
        return q_total, targets.unsqueeze(1)

    def _sample_replay(self, batch_size: int) -> Any:
        if self.independent_minibatches:
            return self.replay_buffer.sample_per_agent(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
        return super()._sample_replay(batch_size)

    def _update_targets(self, tau: float) -> None:
        super()._update_targets(tau)
        polyak_update(self.policy.mixer.parameters(), self.policy.mixer_target.parameters(), tau)
