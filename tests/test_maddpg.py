"""MADDPG: gradient isolation, critic inputs, Ind/Team targets, learning, save/load, bad input."""

import numpy as np
import pytest
import torch as th
from bandits import TeamQuadraticGame
from gymnasium import spaces
from stable_baselines3.common.noise import NormalActionNoise, VectorizedActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnvWrapper

from sb3_mqf import MADDPG
from sb3_mqf.common.buffers import JointReplayBufferSamples
from sb3_mqf.envs import make_vec_env


@pytest.fixture
def one_thread():
    """Single-threaded torch for the timed-by-budget learning test (2 shared cores)."""
    previous = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(previous)


def small_model(n_envs=2, **kwargs):
    env = make_vec_env(TeamQuadraticGame, n_envs=n_envs, seed=0)
    kwargs = (
        dict(learning_starts=8, batch_size=8, train_freq=1, policy_kwargs=dict(net_arch=[16]), seed=0)
        | kwargs
    )
    return MADDPG("MlpPolicy", env, **kwargs)


def hand_batch(obs_dim=2, act_dim=2):
    """Three joint transitions of two agents with distinct rewards and terminal flags."""
    g = th.Generator().manual_seed(0)
    return JointReplayBufferSamples(
        observations=th.rand(3, 2, obs_dim, generator=g),
        actions=th.rand(3, 2, act_dim, generator=g) * 2 - 1,
        next_observations=th.rand(3, 2, obs_dim, generator=g),
        rewards=th.tensor([[1.0, -2.0], [0.5, 0.25], [-1.0, 3.0]]),
        dones=th.tensor([[1.0], [0.0], [0.0]]),
        agent_dones=th.tensor([[1.0, 0.0], [0.0, 0.0], [0.0, 0.0]]),
    )


def test_actor_loss_gradient_reaches_only_own_actor():
    model = small_model()
    policy = model.policy
    data = hand_batch()
    for i in range(2):
        policy.actor.zero_grad()
        policy.actor_losses(data.observations, data.actions)[i].backward()
        for param in policy.actor.parameters():  # [n_agents, ...]: member j is agent j's actor
            assert param.grad[i].abs().sum() > 0
            assert th.all(param.grad[1 - i] == 0), f"agent {i}'s actor loss reached agent {1 - i}'s actor"

    # The check can fail: feeding every agent's mu into every critic leaks gradient across actors.
    policy.actor.zero_grad()
    policy.q_values(data.observations, policy.actions(data.observations))[:, 0].mean().backward()
    assert policy.actor.weights[0].grad[1].abs().sum() > 0


def test_summed_actor_loss_gives_each_actor_its_own_gradient():
    policy = small_model().policy
    data = hand_batch()
    grads = []
    for i in range(2):
        policy.actor.zero_grad()
        policy.actor_losses(data.observations, data.actions)[i].backward()
        grads.append([p.grad[i].clone() for p in policy.actor.parameters()])
    policy.actor.zero_grad()
    policy.actor_losses(data.observations, data.actions).sum().backward()
    for i in range(2):
        for own, param in zip(grads[i], policy.actor.parameters(), strict=True):
            assert th.allclose(param.grad[i], own)


@pytest.mark.parametrize("share", [False, True])
def test_critic_input_layout(share):
    policy = small_model(share_parameters=share).policy
    data = hand_batch()
    b, n, obs_dim, act_dim = 3, 2, 2, 2
    x = policy.critic_input(data.observations, data.actions)
    extra = n if share else 0
    assert x.shape == (b, n, n * obs_dim + n * act_dim + extra) and policy.critic_in_dim == x.shape[-1]
    for i in range(n):
        expected = [data.observations.reshape(b, -1), data.actions.reshape(b, -1)]
        if share:
            expected.append(th.eye(n)[i].expand(b, n))
        assert th.equal(x[:, i], th.cat(expected, dim=1))
    # per-critic joint actions: critic i gets joint[:, i]
    joint = th.stack([data.actions, -data.actions], dim=1)  # [B, critic, agent, d]
    x = policy.critic_input(data.observations, joint)
    assert th.equal(x[:, 1, n * obs_dim : n * obs_dim + n * act_dim], -data.actions.reshape(b, -1))
    assert policy.q_values(data.observations, data.actions).shape == (b, n)


def test_actor_loss_replaces_only_own_action():
    policy = small_model().policy
    data = hand_batch()
    mu = policy.actions(data.observations).detach()
    expected = []
    for i in range(2):
        joint = data.actions.clone()
        joint[:, i] = mu[:, i]
        expected.append(-policy.q_values(data.observations, joint)[:, i].mean())
    assert th.allclose(policy.actor_losses(data.observations, data.actions), th.stack(expected))


def test_individual_targets_use_own_rewards_and_own_dones():
    model = small_model(reward="individual", gamma=0.9)
    data = hand_batch()
    with th.no_grad():
        next_q = model.policy.q_values(
            data.next_observations, model.policy.actions(data.next_observations, target=True), target=True
        )
    expected = data.rewards + 0.9 * (1 - data.agent_dones) * next_q
    assert th.allclose(model.critic_targets(data), expected)
    # agent 0 terminated in row 0, agent 1 did not: only agent 1 bootstraps there
    assert th.isclose(model.critic_targets(data)[0, 0], th.tensor(1.0))
    assert not th.isclose(model.critic_targets(data)[0, 1], th.tensor(-2.0))


def test_team_targets_use_the_sum_of_rewards_and_copy_done():
    model = small_model(reward="team", gamma=0.9)
    data = hand_batch()
    with th.no_grad():
        next_q = model.policy.q_values(
            data.next_observations, model.policy.actions(data.next_observations, target=True), target=True
        )
    team = data.rewards.sum(1, keepdim=True)
    expected = team + 0.9 * (1 - data.dones) * next_q
    assert th.allclose(model.critic_targets(data), expected)
    assert th.allclose(model.critic_targets(data)[0], team[0].expand(2))  # copy terminal: no bootstrap


def test_team_reward_is_the_sum_whatever_the_reported_return_weight():
    class Weighted(TeamQuadraticGame):
        team_return_weight = 0.25  # scales the reported team return only

    model = MADDPG("MlpPolicy", make_vec_env(Weighted, n_envs=1, seed=0), reward="team", learning_starts=8)
    data = hand_batch()
    rewards, _ = model.rewards_and_dones(data)
    assert th.allclose(rewards, data.rewards.sum(1, keepdim=True).expand_as(rewards))


@pytest.mark.parametrize("reward", ["team", "individual"])
def test_maddpg_reaches_joint_optimum(reward, one_thread):
    game = TeamQuadraticGame()
    env = make_vec_env(TeamQuadraticGame, n_envs=4, seed=0)
    model = MADDPG(
        "MlpPolicy",
        env,
        reward=reward,
        learning_rate=1e-3,
        learning_starts=400,
        batch_size=64,
        train_freq=1,
        max_grad_norm=None,
        policy_kwargs=dict(net_arch=[64, 64]),
        seed=0,
    )
    model.learn(5000)  # 625 environment steps of 4 copies x 2 agents
    actions, _ = model.predict(np.zeros((2, 2), np.float32), deterministic=True)
    assert np.abs(actions - game.optima).max() < 0.1


def test_train_logs_losses_and_separate_learning_rates():
    model = small_model(learning_rate=1e-3, critic_learning_rate=1e-2)
    model.learn(40)
    model.train(gradient_steps=2, batch_size=8)
    logged = model.logger.name_to_value
    assert {"train/actor_loss", "train/critic_loss"} <= set(logged)
    assert model.policy.actor_optimizer.param_groups[0]["lr"] == 1e-3
    assert model.policy.critic_optimizer.param_groups[0]["lr"] == 1e-2
    assert isinstance(model.action_noise, VectorizedActionNoise) and model.action_noise.n_envs == 4


def test_targets_follow_online_nets_by_tau():
    model = small_model(tau=0.5, max_grad_norm=None)
    model.learn(40)
    before = model.policy.actor_target.weights[0].detach().clone()
    model.train(gradient_steps=1, batch_size=8)
    online = model.policy.actor.weights[0].detach()
    assert th.allclose(model.policy.actor_target.weights[0], 0.5 * online + 0.5 * before)


def test_explicit_gaussian_noise_is_used():
    noise = NormalActionNoise(np.zeros(2), 0.3 * np.ones(2))
    model = small_model(action_noise=noise)
    assert model.action_noise is noise


class _FakeAgentsLayout(VecEnvWrapper):
    """An agents-layout-looking VecEnv over a gymnasium env, to feed bad action spaces."""

    layout = "agents"
    n_agents = 2
    team_return_weight = 1.0

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        return self.venv.step_wait()


def test_bad_input_is_refused_with_clear_errors():
    import gymnasium as gym

    with pytest.raises(ValueError, match=r"unknown reward 'shared'.*'individual', 'team'"):
        small_model(reward="shared")
    with pytest.raises(ValueError, match=r"unknown noise_type 'ou'"):
        small_model(noise_type="ou")
    with pytest.raises(ValueError, match=r"'agents' layout, got a VecEnv with the 'central' layout"):
        MADDPG("MlpPolicy", make_vec_env(TeamQuadraticGame, layout="central", seed=0))
    with pytest.raises(ValueError, match=r"agents layout"):
        MADDPG("MlpPolicy", "Pendulum-v1")
    discrete = _FakeAgentsLayout(DummyVecEnv([lambda: gym.make("CartPole-v1")] * 2))
    with pytest.raises(ValueError, match=r"continuous Box action space, got Discrete\(2\)"):
        MADDPG("MlpPolicy", discrete)

    class Unbounded(TeamQuadraticGame):
        def action_space(self, agent):
            return spaces.Box(-np.inf, np.inf, (2,), np.float32)

    with pytest.raises(ValueError, match=r"finite bounds"):
        MADDPG("MlpPolicy", make_vec_env(Unbounded, seed=0))
    with pytest.raises(ValueError, match=r"multiple of 2 observation rows"):
        small_model().predict(np.zeros((3, 2), np.float32))
