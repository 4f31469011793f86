"""IDDPG and CDDPG: the paper's defaults, team returns, two learning rates, noise options, bad input."""

import numpy as np
import pytest
from bandits import TeamQuadraticGame
from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise, VectorizedActionNoise
from torch import nn

from sb3_mqf import CDDPG, IDDPG, MADDPG
from sb3_mqf.common.utils import make_action_noise
from sb3_mqf.ddpg import DDPGPolicy
from sb3_mqf.envs import make_vec_env

ENV_ID = "LandmarkCapture-2A2L-v0"
SMALL = dict(learning_starts=100, batch_size=16, train_freq=1, policy_kwargs=dict(net_arch=[16]), seed=0)


def test_team_return_is_the_sum_of_the_agents_rewards():
    """The agents layout's episode record, which IDDPG and MADDPG log, is the team return, once per copy."""
    env = make_vec_env(TeamQuadraticGame, n_envs=2, seed=0)
    model = IDDPG("MlpPolicy", env, **SMALL)
    model.learn(40)  # 10 steps of one-step episodes in 2 copies of 2 agents
    rewards = model.replay_buffer.rewards[: model.replay_buffer.pos]  # [steps, copy * 2 + agent]
    team = rewards.reshape(len(rewards), 2, 2).sum(-1).reshape(-1)  # episodes in (step, copy) order
    logged = np.array([ep["r"] for ep in model.ep_info_buffer])
    assert len(logged) == 20
    np.testing.assert_allclose(logged, team, atol=1e-5)


def test_ddpg_baselines_default_to_the_papers_hyperparameters():
    iddpg = IDDPG("MlpPolicy", make_vec_env(ENV_ID, n_envs=1, seed=0))
    cddpg = CDDPG("MlpPolicy", ENV_ID, seed=0)  # an id builds the central layout
    for model, steps_per_update in ((iddpg, 50), (cddpg, 10)):
        assert isinstance(model.policy, DDPGPolicy)
        assert model.train_freq.frequency == steps_per_update
        assert (model.batch_size, model.buffer_size, model.learning_starts) == (512, 500_000, 10_000)
        assert (model.tau, model.gamma) == (0.005, 0.99)
        assert model.actor.optimizer.param_groups[0]["lr"] == 2.5e-5
        assert model.critic.optimizer.param_groups[0]["lr"] == 2.5e-4
        assert isinstance(model.action_noise, OrnsteinUhlenbeckActionNoise)
        actor_layers = [m for m in model.actor.mu if not isinstance(m, nn.Linear)]
        critic_layers = [m for m in model.critic.qf0 if not isinstance(m, nn.Linear)]
        assert [type(m) for m in actor_layers] == [nn.Tanh, nn.Tanh, nn.Tanh]  # 2 hidden + output squash
        assert [type(m) for m in critic_layers] == [nn.ReLU, nn.ReLU]
        assert [m.out_features for m in model.actor.mu if isinstance(m, nn.Linear)][:-1] == [256, 256]
    assert cddpg.get_env().layout == "central" and len(cddpg.critic.optimizer.param_groups) == 1
    maddpg = MADDPG("MlpPolicy", ENV_ID, seed=0)
    assert maddpg.policy.net_arch == [256, 256, 256] and maddpg.policy.activation_fn is nn.ReLU
    assert (maddpg.tau, maddpg.train_freq.frequency, maddpg.learning_rate) == (0.01, 50, 1e-3)
    assert maddpg.policy.critic_optimizer.param_groups[0]["lr"] == 1e-3


def test_critic_learning_rate_survives_training_and_schedules():
    env = make_vec_env(ENV_ID, n_envs=1, seed=0)
    model = IDDPG("MlpPolicy", env, learning_rate=lambda p: 1e-3 * p, critic_learning_rate=1e-2, **SMALL)
    model.learn(300)
    assert model.critic.optimizer.param_groups[0]["lr"] == 1e-2
    assert model.actor.optimizer.param_groups[0]["lr"] < 1e-3
    # SB3 vectorises the single-index noise over the agents layout's indices
    assert isinstance(model.action_noise, VectorizedActionNoise) and model.action_noise.n_envs == 2
    same = IDDPG("MlpPolicy", env, critic_learning_rate=None, **SMALL)
    assert same.critic.optimizer.param_groups[0]["lr"] == same.actor.optimizer.param_groups[0]["lr"]


def test_noise_options():
    env = make_vec_env(ENV_ID, n_envs=1, seed=0)
    assert IDDPG("MlpPolicy", env, noise_type=None, **SMALL).action_noise is None
    noise = make_action_noise("normal", 0.2, env.action_space)
    assert np.allclose(noise._sigma, 0.2)
    given = OrnsteinUhlenbeckActionNoise(np.zeros(2), np.ones(2))
    assert (
        CDDPG("MlpPolicy", make_vec_env(ENV_ID, layout="central", seed=0), action_noise=given).action_noise
        is given
    )


def test_bad_input_is_refused_with_clear_errors():
    agents = make_vec_env(ENV_ID, n_envs=1, seed=0)
    central = make_vec_env(ENV_ID, n_envs=1, layout="central", seed=0)
    with pytest.raises(ValueError, match=r"IDDPG needs the 'agents' layout"):
        IDDPG("MlpPolicy", central)
    with pytest.raises(ValueError, match=r"CDDPG needs the 'central' layout"):
        CDDPG("MlpPolicy", agents)
    with pytest.raises(ValueError, match=r"IDDPG needs a multi-agent VecEnv with the agents layout"):
        IDDPG("MlpPolicy", "Pendulum-v1")
    with pytest.raises(ValueError, match=r"CDDPG needs a continuous Box action space, got Discrete\(2\)"):
        CDDPG("MlpPolicy", "CartPole-v1")
    with pytest.raises(ValueError, match=r"unknown noise_type 'gaussian'.*'ornstein-uhlenbeck', 'normal'"):
        IDDPG("MlpPolicy", agents, noise_type="gaussian")
    with pytest.raises(ValueError, match=r"noise_std must be >= 0"):
        CDDPG("MlpPolicy", central, noise_std=-1.0)


def test_cddpg_runs_single_agent_envs_as_plain_ddpg():
    model = CDDPG("MlpPolicy", "Pendulum-v1", **SMALL)
    model.learn(120)
    assert model._n_updates > 0
