"""MATD3 (Ackermann et al., 2019): MADDPG with TD3's three changes, MATD3-Ind and MATD3-Team.

MADDPG (:class:`~sb3_mqf.maddpg.maddpg.MADDPG`: decentralised actors, centralised critics,
joint replay, ``reward="individual" | "team"``) with, as TD3 (Fujimoto et al., 2018):

* twin centralised critics ``Q_1i, Q_2i`` per agent, and the target takes their minimum;
* target policy smoothing: clipped Gaussian noise on every agent's target action;
* delayed updates: the actors and all target networks change every ``policy_delay``
  critic updates (gradient steps are counted over training, as SB3's ``_n_updates``).

One gradient step, for every agent at once::

    a'_j   = clip(mu_j_target(o'_j) + clip(eps_j, -c, c), -1, 1),  eps_j ~ N(0, sigma^2)
    y_i    = r_i + gamma * (1 - d_i) * min_k Q_ki_target(o', a'_1..a'_N)
    L_Q    = sum_i sum_k mean_B (Q_ki(o, a_1..a_N) - y_i)^2
    every policy_delay steps:
    L_mu   = sum_i -mean_B Q_1i(o, a_1..mu_i(o_i)..a_N)           # critic 1, own action only
    w_T   <- tau * w + (1 - tau) * w_T                            # actors and critics

MATD3 is not one of the paper's methods: it is a stronger DDPG-family baseline.
"""

from __future__ import annotations

from typing import Any, ClassVar

import torch as th
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_mqf.maddpg.maddpg import MADDPG
from sb3_mqf.matd3.policies import MATD3Policy, MlpPolicy


class MATD3(MADDPG):
    """Multi-agent TD3: MADDPG with twin critics, target policy smoothing and delayed actor updates.

    :param policy: ``"MlpPolicy"`` or a :class:`~sb3_mqf.matd3.policies.MATD3Policy` subclass
        (``policy_kwargs=dict(n_critics=...)``: critics per agent, default 2)
    :param env: an agents-layout VecEnv (``make_vec_env(id, layout="agents")``) or a scenario id
    :param learning_rate: actor learning rate
    :param critic_learning_rate: critic learning rate; ``None`` uses ``learning_rate``
    :param buffer_size: replay size in agent transitions, SB3's meaning
    :param learning_starts: uniformly random agent transitions before learning
    :param batch_size: joint transitions per minibatch
    :param tau: soft target update coefficient of actors and critics
    :param gamma: discount factor
    :param train_freq: environment steps between updates
    :param gradient_steps: gradient steps per update
    :param action_noise: exploration noise added to the actors' scaled actions; ``None``
        builds one from ``noise_type`` and ``noise_std``
    :param noise_type: ``"normal"`` (Gaussian), ``"ornstein-uhlenbeck"`` or ``None`` (no noise),
        used only when ``action_noise`` is ``None``
    :param noise_std: standard deviation of the default exploration noise in the scaled ``[-1, 1]`` space
    :param reward: ``"individual"`` (MATD3-Ind) or ``"team"`` (MATD3-Team)
    :param share_parameters: one actor and one set of critics for all agents, or one of each
        per agent (``False``, the default)
    :param agent_id: append a one-hot agent id to each actor's observation
    :param max_grad_norm: clip each agent's actor and each critic's gradient norm to this value;
        ``None``: no clipping
    :param policy_delay: critic updates per actor and target update (TD3: 2)
    :param target_policy_noise: standard deviation of the smoothing noise on the target
        actions, in the scaled ``[-1, 1]`` space (TD3: 0.2)
    :param target_noise_clip: the smoothing noise is clipped to ``[-target_noise_clip,
        target_noise_clip]`` (TD3: 0.5)
    :param stats_window_size: episodes averaged for the rollout logs
    :param tensorboard_log: TensorBoard log folder
    :param policy_kwargs: policy keyword arguments (``net_arch``, default 3 x 256;
        ``activation_fn``, default ReLU; ``n_critics``, default 2; optimizer settings)
    :param verbose: 0 none, 1 info, 2 debug
    :param seed: random seed (also seeds the env built from an id)
    :param device: torch device
    :param _init_setup_model: build the networks at construction

    Timesteps count agent transitions, ``train_freq`` and ``gradient_steps`` environment steps
    (:func:`~sb3_mqf.common.utils.indices_per_copy`).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MlpPolicy}
    policy: MATD3Policy

    def __init__(
        self,
        policy: str | type[MATD3Policy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 1e-3,
        critic_learning_rate: float | Schedule | None = None,
        buffer_size: int = 500_000,
        learning_starts: int = 10_000,
        batch_size: int = 512,
        tau: float = 0.01,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 50,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        noise_type: str | None = "normal",
        noise_std: float = 0.1,
        reward: str = "individual",
        share_parameters: bool = False,
        agent_id: bool = False,
        max_grad_norm: float | None = 0.5,
        policy_delay: int = 2,
        target_policy_noise: float = 0.2,
        target_noise_clip: float = 0.5,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        if isinstance(policy_delay, bool) or not isinstance(policy_delay, int) or policy_delay < 1:
            raise ValueError(f"policy_delay={policy_delay!r} is out of range: expected an integer >= 1")
        for name, value in (
            ("target_policy_noise", target_policy_noise),
            ("target_noise_clip", target_noise_clip),
        ):
            if not isinstance(value, (int, float)) or isinstance(value, bool) or value < 0:
                raise ValueError(f"{name}={value!r} is out of range: expected a number >= 0")
        self.policy_delay = policy_delay
        self.target_policy_noise = float(target_policy_noise)
        self.target_noise_clip = float(target_noise_clip)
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
            reward=reward,
            share_parameters=share_parameters,
            agent_id=agent_id,
            max_grad_norm=max_grad_norm,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=_init_setup_model,
        )

    def target_actions(self, next_obs: th.Tensor) -> th.Tensor:
        """Smoothed target actions ``clip(mu_j_target(o'_j) + clip(eps_j, -c, c), -1, 1)``, ``[B, N, d]``.

        Every agent's target action gets its own noise ``eps_j ~ N(0, target_policy_noise^2)``
        (torch's global generator, seeded with the model), clipped to ``c = target_noise_clip``.

        :param next_obs: next observations ``[B, N, obs_dim]``
        """
        actions = self.policy.actions(next_obs, target=True)
        noise = th.randn(actions.shape, dtype=actions.dtype, device=actions.device) * self.target_policy_noise
        noise = noise.clamp_(-self.target_noise_clip, self.target_noise_clip)
        return (actions + noise).clamp(-1.0, 1.0)
