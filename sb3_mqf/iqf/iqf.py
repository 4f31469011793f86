"""IQF: independent Q-functionals, one per agent, each learning from its own reward.

The multi-agent analogue of independent Q-learning on the agents layout. The
update is QF's, for every agent at once::

    y_i = r_i + gamma * (1 - terminal) * max_{a' in A'} Q_i_target(s'_i, a')

Samples are joint transitions (:class:`~sb3_mqf.common.buffers.JointReplayBuffer`),
so one coefficient network per agent (the default, the paper's setting) sees its
own agent's rows; with ``share_parameters=True`` all agents train one network,
optionally told apart by a one-hot id.
"""

from __future__ import annotations

from typing import Any

import torch as th
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_mqf.common.buffers import JointReplayBuffer
from sb3_mqf.common.utils import require_agents_layout
from sb3_mqf.envs.env_util import resolve_env
from sb3_mqf.qf.policies import QFunctionalPolicy
from sb3_mqf.qf.qf import QF


class IQF(QF):
    """Independent Q-functionals on the agents layout.

    Takes QF's arguments (see :class:`~sb3_mqf.qf.qf.QF`) plus:

    :param env: an agents-layout VecEnv (``make_vec_env(id, layout="agents")``) or a scenario id
    :param share_parameters: one coefficient network for all agents, or one per agent (``False``,
        the default: the paper's setting)
    :param agent_id: append a one-hot agent id to each agent's observation
    :param target_update_interval: ``None``: soft updates; an int: copy the online networks onto
        the targets every that many VecEnv steps, i.e. environment steps of each copy
    :param replay_buffer_kwargs: keyword arguments of the
        :class:`~sb3_mqf.common.buffers.JointReplayBuffer`, e.g. SB3's
        ``dict(handle_timeout_termination=False)``: time-limit truncations become terminals
        (no bootstrap through them), as in the authors' walker runs on PettingZoo 1.23

    Timesteps count agent transitions, ``train_freq`` and ``gradient_steps`` environment steps
    (:func:`~sb3_mqf.common.utils.indices_per_copy`). SB3 also counts an episode per agent,
    so ``train_freq`` in episodes is refused here.
    """

    layout = "agents"

    def __init__(
        self,
        policy: str | type[QFunctionalPolicy],
        env: GymEnv | str,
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
        if isinstance(train_freq, tuple) and len(train_freq) > 1 and str(train_freq[1]).startswith("episode"):
            raise ValueError(
                f"train_freq={train_freq!r}: on the agents layout SB3 counts one episode per agent, "
                "so give train_freq in steps (an int or (n, 'step'))"
            )
        env = resolve_env(env, self.layout, type(self).__name__, seed)
        n_agents = None if env is None else require_agents_layout(env, type(self).__name__)
        policy_kwargs = dict(policy_kwargs or {})
        if n_agents is not None:
            policy_kwargs.update(n_agents=n_agents, share_parameters=share_parameters, agent_id=agent_id)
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
            replay_buffer_class=JointReplayBuffer,
            replay_buffer_kwargs={
                **(replay_buffer_kwargs or {}),
                **({} if n_agents is None else {"n_agents": n_agents}),
            },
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
