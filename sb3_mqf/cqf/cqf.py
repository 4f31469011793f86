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

import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_mqf.envs.env_util import resolve_env
from sb3_mqf.qf.policies import QFunctionalPolicy
from sb3_mqf.qf.qf import QF

#: Joint bases with more terms than this trigger a warning.
LARGE_BASIS_TERMS = 256


class CQF(QF):
    """Centralised Q-functionals on the central layout.

    Warns when the joint basis has more than ``LARGE_BASIS_TERMS`` terms.

    :param policy: ``"MlpQFunctional"`` (alias ``"MlpPolicy"``) or a
        :class:`~sb3_mqf.qf.policies.QFunctionalPolicy` subclass
    :param env: a central-layout VecEnv (``make_vec_env(id, layout="central")``) or a scenario id
    :param learning_rate: Adam learning rate, constant or schedule
    :param buffer_size: replay buffer size, in joint transitions
    :param learning_starts: uniformly random steps before learning starts
    :param batch_size: minibatch size
    :param tau: soft target update coefficient, applied after every gradient step
    :param target_update_interval: ``None``: soft updates; an int: copy the online network onto
        the target every that many VecEnv steps (see :class:`~sb3_mqf.qf.qf.QF`)
    :param gamma: discount factor
    :param train_freq: update the model every ``train_freq`` steps (or ``(n, "episode")``)
    :param gradient_steps: gradient steps per update (-1: as many as environment steps collected)
    :param action_noise: SB3 action noise added to the greedy joint action in the scaled space
    :param replay_buffer_class: replay buffer class (default SB3's ``ReplayBuffer``)
    :param replay_buffer_kwargs: keyword arguments of the replay buffer
    :param optimize_memory_usage: SB3's memory-efficient replay buffer variant
    :param n_steps: n-step returns (SB3's ``NStepReplayBuffer``)
    :param exploration_fraction: fraction of training over which epsilon decays linearly
    :param exploration_initial_eps: initial probability of a uniformly random joint action
    :param exploration_final_eps: final probability of a uniformly random joint action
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

    layout = "central"

    def __init__(
        self,
        policy: str | type[QFunctionalPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-4,
        buffer_size: int = 500_000,
        learning_starts: int = 10_000,
        batch_size: int = 512,
        tau: float = 0.005,
        target_update_interval: int | None = None,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        n_steps: int = 1,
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
        super().__init__(
            policy,
            resolve_env(env, self.layout, type(self).__name__, seed),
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
            replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage,
            n_steps=n_steps,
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
